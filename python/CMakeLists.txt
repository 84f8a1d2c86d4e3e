# The `receptune` Python module (docs/python.md): a pybind11 extension `receptune._receptune`
# plus the pure-Python package around it. Built when Python 3 (interpreter and development
# files) and pybind11 are found; -DRECEPTUNE_BUILD_PYTHON=OFF turns it off.
#
# Which Python: Debian's /usr/bin/python3 when it exists (that is the interpreter the Debian
# packages python3-dev, python3-pybind11, python3-numpy and python3-pytest belong to, and the one a
# pyenv or conda python earlier on PATH would hide); -DPython_EXECUTABLE=/path/to/python3 chooses
# another one (it then needs numpy, and pytest for the tests).
if(NOT DEFINED Python_EXECUTABLE AND EXISTS /usr/bin/python3)
  set(Python_EXECUTABLE /usr/bin/python3 CACHE FILEPATH "Python interpreter the receptune module is built for")
endif()
find_package(Python 3.8 COMPONENTS Interpreter Development.Module)
if(Python_FOUND)
  set(PYBIND11_FINDPYTHON ON)
  find_package(pybind11 2.6 CONFIG QUIET)
endif()
if(NOT Python_FOUND OR NOT pybind11_FOUND)
  message(STATUS "receptune Python module: not built (needs Python 3 development files and pybind11; "
                 "Debian: python3-dev python3-pybind11 pybind11-dev)")
  return()
endif()
message(STATUS "receptune Python module: built for ${Python_EXECUTABLE} (Python ${Python_VERSION})")

# The package in the build tree: PYTHONPATH=<build>/python makes `import receptune` work.
set(RECEPTUNE_PYTHON_BUILD_DIR ${PROJECT_BINARY_DIR}/python/receptune)
pybind11_add_module(_receptune MODULE src/module.cpp src/convert.cpp src/python_optimizer.cpp)
target_link_libraries(_receptune PRIVATE framework receptune_bench builtin_controllers builtin_optimizers nlohmann_json::nlohmann_json)
target_include_directories(_receptune PRIVATE ${PROJECT_SOURCE_DIR}/framework/src)
target_compile_options(_receptune PRIVATE -Wall -Wextra)
set_target_properties(_receptune PROPERTIES LIBRARY_OUTPUT_DIRECTORY ${RECEPTUNE_PYTHON_BUILD_DIR})
set(RECEPTUNE_PYTHON_FILES __init__.py __init__.pyi py.typed)
foreach(f ${RECEPTUNE_PYTHON_FILES})
  configure_file(receptune/${f} ${RECEPTUNE_PYTHON_BUILD_DIR}/${f} COPYONLY)
endforeach()

# Installed into <prefix>/<RECEPTUNE_PYTHON_INSTALL_DIR>/receptune, finding libreceptune.so in
# <prefix>/lib through its RPATH: PYTHONPATH=<prefix>/lib/python3.X/site-packages python3 -c "import receptune".
include(GNUInstallDirs)
set(RECEPTUNE_PYTHON_INSTALL_DIR "${CMAKE_INSTALL_LIBDIR}/python${Python_VERSION_MAJOR}.${Python_VERSION_MINOR}/site-packages"
    CACHE STRING "Where cmake --install puts the receptune Python package (relative to the prefix)")
file(RELATIVE_PATH _py_to_lib ${CMAKE_INSTALL_PREFIX}/${RECEPTUNE_PYTHON_INSTALL_DIR}/receptune
     ${CMAKE_INSTALL_PREFIX}/${CMAKE_INSTALL_LIBDIR})
set_property(TARGET _receptune PROPERTY INSTALL_RPATH "$ORIGIN/${_py_to_lib}")
install(TARGETS _receptune LIBRARY DESTINATION ${RECEPTUNE_PYTHON_INSTALL_DIR}/receptune)
foreach(f ${RECEPTUNE_PYTHON_FILES})
  install(FILES receptune/${f} DESTINATION ${RECEPTUNE_PYTHON_INSTALL_DIR}/receptune)
endforeach()

# pytest suites (tests/python), run by ctest with the build-tree package on PYTHONPATH.
if(RECEPTUNE_BUILD_TESTS)
  execute_process(COMMAND ${Python_EXECUTABLE} -c "import pytest, numpy" RESULT_VARIABLE _pytest_missing
                  OUTPUT_QUIET ERROR_QUIET)
  if(_pytest_missing)
    message(STATUS "receptune Python tests: not run (${Python_EXECUTABLE} lacks pytest or numpy; Debian: python3-pytest python3-numpy)")
  else()
    if(RECEPTUNE_SANITIZE)
      execute_process(COMMAND ${CMAKE_CXX_COMPILER} -print-file-name=libasan.so OUTPUT_VARIABLE _asan_runtime
                      OUTPUT_STRIP_TRAILING_WHITESPACE)
      # libstdc++ too: ASan finds the real __cxa_throw when it starts, and the interpreter does
      # not link libstdc++, so without it the first C++ exception aborts in ASan's interceptor.
      execute_process(COMMAND ${CMAKE_CXX_COMPILER} -print-file-name=libstdc++.so OUTPUT_VARIABLE _cxx_runtime
                      OUTPUT_STRIP_TRAILING_WHITESPACE)
      if(NOT IS_ABSOLUTE "${_asan_runtime}" OR NOT IS_ABSOLUTE "${_cxx_runtime}")
        unset(_asan_runtime)
      else()
        get_filename_component(_cxx_runtime "${_cxx_runtime}" REALPATH)
        set(_asan_runtime "${_asan_runtime}:${_cxx_runtime}")
      endif()
    endif()
    file(GLOB RECEPTUNE_PYTHON_TESTS CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/tests/python/test_*.py)
    foreach(t ${RECEPTUNE_PYTHON_TESTS})
      get_filename_component(name ${t} NAME_WE)
      add_test(NAME python_${name}
               COMMAND ${Python_EXECUTABLE} -m pytest -q -p no:cacheprovider ${t})
      set_tests_properties(python_${name} PROPERTIES TIMEOUT 300
        ENVIRONMENT "PYTHONDONTWRITEBYTECODE=1;PYTHONPATH=${PROJECT_BINARY_DIR}/python;RECEPTUNE_BINARY=$<TARGET_FILE:receptune>;RECEPTUNE_SOURCE_DIR=${PROJECT_SOURCE_DIR}")
      if(RECEPTUNE_SANITIZE AND _asan_runtime)
        # The interpreter is not instrumented: the ASan runtime must be loaded first, and the
        # interpreter's own allocations alive at exit are no leaks of ours.
        set_property(TEST python_${name} APPEND PROPERTY ENVIRONMENT
                     "LD_PRELOAD=${_asan_runtime};ASAN_OPTIONS=halt_on_error=1:abort_on_error=1:detect_leaks=0")
      endif()
    endforeach()
    # The scipy example at a small budget (skipped, saying so, when scipy is missing: exit 77).
    add_test(NAME python_example_scipy_de
             COMMAND ${Python_EXECUTABLE} ${PROJECT_SOURCE_DIR}/examples/python/scipy_de.py --budget 600 --seeds 2)
    set_tests_properties(python_example_scipy_de PROPERTIES TIMEOUT 300 SKIP_RETURN_CODE 77
      ENVIRONMENT "PYTHONDONTWRITEBYTECODE=1;PYTHONPATH=${PROJECT_BINARY_DIR}/python")
    if(RECEPTUNE_SANITIZE AND _asan_runtime)
      set_property(TEST python_example_scipy_de APPEND PROPERTY ENVIRONMENT
                   "LD_PRELOAD=${_asan_runtime};ASAN_OPTIONS=halt_on_error=1:abort_on_error=1:detect_leaks=0")
    endif()
  endif()
endif()
