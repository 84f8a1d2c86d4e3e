#pragma once
// Conversions between Python objects and the library's types for the `receptune._receptune`
// extension (docs/python.md). Bad shapes and values are receptune::Error with a one-line message
// naming the argument, so they reach Python as receptune.Error. Call with the GIL held.
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>

#include <optional>
#include <string>
#include <vector>

#include <Eigen/Dense>
#include <nlohmann/json.hpp>

namespace receptune::python {

namespace py = pybind11;

/// JSON -> Python; non-finite numbers become None, as in the CLI's JSON text (JSON has no inf/NaN).
py::object to_python(const nlohmann::json& j);
py::array_t<double> to_numpy(const Eigen::VectorXd& v);
py::array_t<double> to_numpy(const std::vector<double>& v);
py::array_t<double> to_numpy(const Eigen::MatrixXd& m);
/// rows.size() x n array.
py::array_t<double> rows_to_numpy(const std::vector<Eigen::VectorXd>& rows, int n);

/// A 1-D vector from a list, tuple or numpy array (non-finite entries kept); other shapes are an Error.
Eigen::VectorXd vector_from(const py::handle& obj, const std::string& what);
/// The same, every entry finite.
Eigen::VectorXd finite_vector_from(const py::handle& obj, const std::string& what);
/// None or a finite number (not a bool).
std::optional<double> optional_number(const py::object& o, const std::string& what);
/// None or an integer (not a bool).
std::optional<long> optional_integer(const py::object& o, const std::string& what);
/// None, or option_text(o): a saturation U or (lo, hi) becomes "U" / "lo,hi" as --saturation takes it.
std::optional<std::string> optional_text(const py::object& o, const std::string& what);
/// A Python value as the text a design option takes (the same text the CLI would pass): bools as
/// true/false, numbers exactly; with `list`, a list or tuple joined with "," (a saturation (lo, hi)).
std::string option_text(const py::handle& v, const std::string& key, bool list = false);

}  // namespace receptune::python
