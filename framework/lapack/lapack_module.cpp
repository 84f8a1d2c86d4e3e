// The built-in module receptune_lapack_module: LAPACK's symmetric tridiagonal eigensolver for the
// modal form of tridiagonal plants (framework/src/modal_form.cpp), opened on first use from
// beside libreceptune.so (receptune/plugin_loader.hpp, builtin_module_symbol). Reference LAPACK
// and its Fortran run-time add a few milliseconds to the start of every process that links them;
// only a tridiagonal (chain) plant needs them.

extern "C" {
void dstemr_(const char* jobz, const char* range, const int* n, double* d, double* e, const double* vl,
             const double* vu, const int* il, const int* iu, int* m, double* w, double* z, const int* ldz,
             const int* nzc, int* isuppz, int* tryrac, double* work, const int* lwork, int* iwork,
             const int* liwork, int* info);

// The module's entry point: dstemr_ with LAPACK's argument list (the caller's declaration,
// modal_form.cpp, is the same type).
__attribute__((visibility("default"))) void receptune_lapack_dstemr(
    const char* jobz, const char* range, const int* n, double* d, double* e, const double* vl, const double* vu,
    const int* il, const int* iu, int* m, double* w, double* z, const int* ldz, const int* nzc, int* isuppz,
    int* tryrac, double* work, const int* lwork, int* iwork, const int* liwork, int* info) {
  dstemr_(jobz, range, n, d, e, vl, vu, il, iu, m, w, z, ldz, nzc, isuppz, tryrac, work, lwork, iwork, liwork, info);
}
}
