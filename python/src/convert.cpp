// Conversions between Python objects and the library's types (convert.hpp).
#include "convert.hpp"

#include <cmath>

#include <receptune/error.hpp>

#include "number_text.hpp"

namespace receptune::python {

// ---------------------------------------------------------------- JSON -> Python
// Non-finite numbers become None, as they do in the CLI's JSON text (JSON has no inf/NaN).
py::object to_python(const nlohmann::json& j) {
  switch (j.type()) {
    case nlohmann::json::value_t::null: return py::none();
    case nlohmann::json::value_t::boolean: return py::bool_(j.get<bool>());
    case nlohmann::json::value_t::number_integer: return py::int_(j.get<long long>());
    case nlohmann::json::value_t::number_unsigned: return py::int_(j.get<unsigned long long>());
    case nlohmann::json::value_t::number_float: {
      const double x = j.get<double>();
      return std::isfinite(x) ? py::object(py::float_(x)) : py::object(py::none());
    }
    case nlohmann::json::value_t::string: return py::str(j.get<std::string>());
    case nlohmann::json::value_t::array: {
      py::list l;
      for (const auto& e : j) l.append(to_python(e));
      return std::move(l);
    }
    case nlohmann::json::value_t::object: {
      py::dict d;
      for (const auto& [k, v] : j.items()) d[py::str(k)] = to_python(v);
      return std::move(d);
    }
    default: return py::none();
  }
}

py::array_t<double> to_numpy(const Eigen::VectorXd& v) {
  py::array_t<double> a(v.size());
  std::copy(v.data(), v.data() + v.size(), a.mutable_data());
  return a;
}
py::array_t<double> to_numpy(const std::vector<double>& v) {
  py::array_t<double> a(static_cast<py::ssize_t>(v.size()));
  std::copy(v.begin(), v.end(), a.mutable_data());
  return a;
}
py::array_t<double> to_numpy(const Eigen::MatrixXd& m) {
  py::array_t<double> a({m.rows(), m.cols()});
  auto r = a.mutable_unchecked<2>();
  for (Eigen::Index i = 0; i < m.rows(); ++i)
    for (Eigen::Index k = 0; k < m.cols(); ++k) r(i, k) = m(i, k);
  return a;
}
py::array_t<double> rows_to_numpy(const std::vector<Eigen::VectorXd>& rows, int n) {
  py::array_t<double> a({static_cast<py::ssize_t>(rows.size()), static_cast<py::ssize_t>(n)});
  auto r = a.mutable_unchecked<2>();
  for (size_t i = 0; i < rows.size(); ++i)
    for (int k = 0; k < n; ++k) r(static_cast<py::ssize_t>(i), k) = rows[i][k];
  return a;
}

// ---------------------------------------------------------------- Python -> C++
// A 1-D array of finite or non-finite floats from any sequence; wrong shapes are an Error.
Eigen::VectorXd vector_from(const py::handle& obj, const std::string& what) {
  if (obj.is_none()) throw Error(what + ": expected a sequence of numbers, got None");
  if (py::isinstance<py::str>(obj) || py::isinstance<py::bytes>(obj))
    throw Error(what + ": expected a sequence of numbers, got a string");
  // Lists and tuples are read without numpy (so that analyze works where numpy is missing).
  if (py::isinstance<py::list>(obj) || py::isinstance<py::tuple>(obj)) {
    const py::sequence seq = py::reinterpret_borrow<py::sequence>(obj);
    Eigen::VectorXd v(static_cast<Eigen::Index>(seq.size()));
    for (size_t i = 0; i < seq.size(); ++i) {
      const py::object e = seq[i];
      if (py::isinstance<py::float_>(e) || py::isinstance<py::int_>(e)) {
        if (py::isinstance<py::bool_>(e)) throw Error(what + ": entry " + std::to_string(i + 1) + " is a bool, not a number");
        v[static_cast<Eigen::Index>(i)] = e.cast<double>();
      } else if (py::isinstance<py::list>(e) || py::isinstance<py::tuple>(e)) {
        throw Error(what + ": expected a 1-D sequence of numbers, got a nested sequence");
      } else if (py::hasattr(e, "__float__") && !py::isinstance<py::str>(e)) {
        v[static_cast<Eigen::Index>(i)] = py::float_(e).cast<double>();  // numpy scalars
      } else {
        throw Error(what + ": entry " + std::to_string(i + 1) + " is not a number");
      }
    }
    return v;
  }
  py::array_t<double, py::array::c_style | py::array::forcecast> a;
  try {
    a = py::array_t<double, py::array::c_style | py::array::forcecast>::ensure(obj);
  } catch (const py::error_already_set&) {
  }
  if (!a) {
    PyErr_Clear();
    throw Error(what + ": expected a sequence of numbers");
  }
  if (a.ndim() == 0) throw Error(what + ": expected a 1-D sequence of numbers, got a scalar");
  if (a.ndim() != 1) throw Error(what + ": expected a 1-D sequence of numbers, got an array of " + std::to_string(a.ndim()) + " dimensions");
  Eigen::VectorXd v(a.shape(0));
  std::copy(a.data(), a.data() + a.shape(0), v.data());
  return v;
}

Eigen::VectorXd finite_vector_from(const py::handle& obj, const std::string& what) {
  Eigen::VectorXd v = vector_from(obj, what);
  for (Eigen::Index i = 0; i < v.size(); ++i)
    if (!std::isfinite(v[i])) throw Error(what + ": entry " + std::to_string(i + 1) + " is not a finite number");
  return v;
}

std::optional<double> optional_number(const py::object& o, const std::string& what) {
  if (o.is_none()) return std::nullopt;
  if (py::isinstance<py::bool_>(o) || !(py::isinstance<py::float_>(o) || py::isinstance<py::int_>(o)))
    throw Error(what + ": expected a number");
  const double x = o.cast<double>();
  if (!std::isfinite(x)) throw Error(what + ": '" + py::str(o).cast<std::string>() + "' is not a finite number");
  return x;
}

std::optional<long> optional_integer(const py::object& o, const std::string& what) {
  if (o.is_none()) return std::nullopt;
  if (py::isinstance<py::bool_>(o) || !py::isinstance<py::int_>(o)) throw Error(what + ": expected an integer");
  try {
    return o.cast<long>();
  } catch (const py::cast_error&) {
    throw Error(what + ": '" + py::str(o).cast<std::string>() + "' is out of range");
  }
}

std::optional<std::string> optional_text(const py::object& o, const std::string& what) {
  if (o.is_none()) return std::nullopt;
  return option_text(o, what, true);
}

// A Python value as the text a design option takes (the same text the CLI would pass).
std::string option_text(const py::handle& v, const std::string& key, bool list) {
  if (py::isinstance<py::bool_>(v)) return v.cast<bool>() ? "true" : "false";
  if (py::isinstance<py::int_>(v)) return py::str(v).cast<std::string>();
  if (py::isinstance<py::float_>(v)) {
    const double x = v.cast<double>();
    if (!std::isfinite(x)) throw Error(key + ": '" + py::str(v).cast<std::string>() + "' is not a finite number");
    return receptune::detail::exact_number(x);
  }
  if (py::isinstance<py::str>(v)) return v.cast<std::string>();
  if (list && (py::isinstance<py::tuple>(v) || py::isinstance<py::list>(v))) {  // (lo, hi) -> "lo,hi", as the CLI takes it
    const py::sequence seq = py::reinterpret_borrow<py::sequence>(v);
    std::string text;
    for (size_t i = 0; i < seq.size(); ++i) {
      const py::object e = seq[i];
      if (py::isinstance<py::tuple>(e) || py::isinstance<py::list>(e)) throw Error(key + ": expected a flat list of values");
      text += (i ? "," : "") + option_text(e, key);
    }
    return text;
  }
  throw Error(key + (list ? ": expected a number, a string or a list of them, got " : ": expected a number or a string, got ") +
              py::str(v.get_type().attr("__name__")).cast<std::string>());
}

}  // namespace receptune::python
