#include <receptune/measured_plant.hpp>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>

#include <receptune/error.hpp>

#include "number_text.hpp"

namespace receptune {

namespace {

constexpr double kPi = 3.14159265358979323846;
// log of the half-power ratio sqrt(2): a resonance is a local maximum of |H| that falls by this
// much on at least one side before any higher sample (the -3 dB points define its bandwidth).
const double kHalfPowerLog = 0.5 * std::log(2.0);

std::string num(double x) { return detail::short_number(x); }

std::string trim(const std::string& s) {
  const auto b = s.find_first_not_of(" \t\r");
  if (b == std::string::npos) return "";
  const auto e = s.find_last_not_of(" \t\r");
  return s.substr(b, e - b + 1);
}

// Splits a data line on commas (or on blanks when the line holds no comma).
std::vector<std::string> split_fields(const std::string& line) {
  std::vector<std::string> out;
  if (line.find(',') != std::string::npos) {
    std::stringstream ss(line);
    std::string item;
    while (std::getline(ss, item, ',')) out.push_back(trim(item));
    if (line.back() == ',') out.push_back("");
  } else {
    std::stringstream ss(line);
    std::string item;
    while (ss >> item) out.push_back(item);
  }
  return out;
}

bool parse_double(const std::string& text, double& x) {
  if (text.empty()) return false;
  char* end = nullptr;
  x = std::strtod(text.c_str(), &end);
  return end == text.c_str() + text.size();
}

// Frequency of the vertex of the parabola through three points (the refined peak of log|H|),
// kept inside [x0, x2]; the middle point when the three are (numerically) collinear.
double parabola_vertex(double x0, double y0, double x1, double y1, double x2, double y2) {
  const double a = (x1 - x0) * (y1 - y2), b = (x1 - x2) * (y1 - y0);
  const double den = a - b;
  if (den == 0.0 || !std::isfinite(den)) return x1;
  const double x = x1 - 0.5 * ((x1 - x0) * a - (x1 - x2) * b) / den;
  return std::isfinite(x) ? std::clamp(x, x0, x2) : x1;
}

// Where log-magnitude `lm` crosses `level` between samples j and j+1 (linear in w).
double crossing(const std::vector<double>& w, const std::vector<double>& lm, std::size_t j, double level) {
  const double t = (level - lm[j]) / (lm[j + 1] - lm[j]);
  return w[j] + t * (w[j + 1] - w[j]);
}

struct Peak {
  double w, half_width;
};

// Resonance peaks of one column: local maxima of |H| whose half-power points are visible on at
// least one side before any higher sample. The half-width (distance from the peak to the -3 dB
// point) approximates |Re p| of a lightly damped pole p (method.md section 3 grid hints).
std::vector<Peak> find_peaks(const std::vector<double>& w, const std::vector<double>& lm) {
  std::vector<Peak> peaks;
  const std::size_t n = w.size();
  for (std::size_t i = 1; i + 1 < n; ++i) {
    if (!(lm[i] > lm[i - 1] && lm[i] >= lm[i + 1])) continue;
    const double level = lm[i] - kHalfPowerLog;
    double left = -1.0, right = -1.0;
    for (std::size_t j = i; j-- > 0;) {
      if (lm[j] > lm[i]) break;
      if (lm[j] < level) { left = crossing(w, lm, j, level); break; }
    }
    for (std::size_t j = i + 1; j < n; ++j) {
      if (lm[j] > lm[i]) break;
      if (lm[j] < level) { right = crossing(w, lm, j - 1, level); break; }
    }
    if (left < 0.0 && right < 0.0) continue;
    const double wp = parabola_vertex(w[i - 1], lm[i - 1], w[i], lm[i], w[i + 1], lm[i + 1]);
    double hw;
    if (left >= 0.0 && right >= 0.0) hw = 0.5 * (right - left);
    else hw = left >= 0.0 ? wp - left : right - wp;
    peaks.push_back({wp, std::max(hw, 0.0)});
  }
  return peaks;
}

}  // namespace

Eigen::MatrixXd MeasuredPlant::read_csv(const std::string& path) {
  namespace fs = std::filesystem;
  std::error_code ec;
  const fs::file_status st = fs::status(path, ec);
  if (!ec && fs::is_directory(st)) throw Error("FRF file '" + path + "' is a folder, not a CSV file");
  // A FIFO or device would block or never end: only regular files, of a bounded size.
  if (!ec && fs::exists(st) && !fs::is_regular_file(st))
    throw Error("FRF file '" + path + "' is not a regular file (FIFO, device or socket)");
  constexpr std::uintmax_t kMaxBytes = 256u << 20;
  if (!ec && fs::exists(st)) {
    const std::uintmax_t bytes = fs::file_size(path, ec);
    if (!ec && bytes > kMaxBytes)
      throw Error("FRF file '" + path + "' has " + std::to_string(bytes) + " bytes, more than the limit of " +
                  std::to_string(kMaxBytes) + " (256 MiB)");
  }
  std::ifstream in(path);
  if (!in) throw Error("cannot open FRF file '" + path + "'");
  return parse_csv(in, path);
}

Eigen::MatrixXd MeasuredPlant::parse_csv(std::istream& in, const std::string& path) {
  std::vector<double> values;
  std::size_t cols = 0, rows = 0, first_data_line = 0;
  bool header_seen = false;
  std::string raw;
  for (std::size_t line_no = 1; std::getline(in, raw); ++line_no) {
    const std::string line = trim(raw.substr(0, raw.find('#')));
    if (line.empty()) continue;
    const std::vector<std::string> fields = split_fields(line);
    std::vector<double> row(fields.size());
    std::size_t bad = fields.size();
    for (std::size_t k = 0; k < fields.size() && bad == fields.size(); ++k)
      if (!parse_double(fields[k], row[k])) bad = k;
    const std::string where = path + ": line " + std::to_string(line_no) + ": ";
    if (bad != fields.size()) {
      if (rows == 0 && !header_seen) { header_seen = true; continue; }  // one header line
      throw Error(where + detail::quoted_excerpt(fields[bad]) + " is not a number");
    }
    if (rows == 0) {
      cols = fields.size();
      first_data_line = line_no;
      if (cols < 3 || cols % 2 == 0)
        throw Error(where + std::to_string(cols) + " columns, expected 1 + 2k (w, then re, im pairs)");
    } else if (fields.size() != cols) {
      throw Error(where + std::to_string(fields.size()) + " columns, expected " + std::to_string(cols) +
                  " as on line " + std::to_string(first_data_line));
    }
    for (std::size_t k = 0; k < cols; ++k)
      if (!std::isfinite(row[k])) throw Error(where + detail::quoted_excerpt(fields[k]) + " is not a finite number");
    values.insert(values.end(), row.begin(), row.end());
    ++rows;
  }
  if (rows == 0) throw Error(path + ": no data rows (expected lines 'w, re, im[, re, im ...]')");
  Eigen::MatrixXd data(rows, cols);
  for (std::size_t r = 0; r < rows; ++r)
    for (std::size_t c = 0; c < cols; ++c) data(r, c) = values[r * cols + c];
  return data;
}

MeasuredPlant::MeasuredPlant(const Eigen::MatrixXd& data, int rhp_poles,
                             std::vector<double> imaginary_axis_poles, std::string source,
                             std::optional<Eigen::VectorXd> sensor)
    : sensor_(std::move(sensor)), source_(std::move(source)) {
  const std::string who = source_ + ": ";
  const Eigen::Index rows = data.rows(), cols = data.cols();
  if (rows < 2) throw Error(who + "needs at least 2 frequency samples, got " + std::to_string(rows));
  if (cols < 3 || cols % 2 == 0)
    throw Error(who + std::to_string(cols) + " columns, expected 1 + 2k (w, then re, im pairs)");
  for (Eigen::Index r = 0; r < rows; ++r)
    for (Eigen::Index c = 0; c < cols; ++c)
      if (!std::isfinite(data(r, c)))
        throw Error(who + "sample " + std::to_string(r + 1) + ", column " + std::to_string(c + 1) +
                    " is not finite");
  if (rhp_poles < 0) throw Error(who + "the number of right-half-plane poles must be >= 0, got " +
                                 std::to_string(rhp_poles));

  w_.resize(rows);
  for (Eigen::Index r = 0; r < rows; ++r) {
    w_[r] = data(r, 0);
    if (r == 0 && !(w_[0] > 0.0))
      throw Error(who + "frequencies must be positive, first is w = " + num(w_[0]));
    if (r > 0 && !(w_[r] > w_[r - 1]))
      throw Error(who + "frequencies must be strictly increasing: sample " + std::to_string(r + 1) +
                  " has w = " + num(w_[r]) + " after " + num(w_[r - 1]));
  }

  const int pairs = static_cast<int>((cols - 1) / 2);
  logmag_.assign(pairs, std::vector<double>(rows));
  phase_.assign(pairs, std::vector<double>(rows));
  for (int j = 0; j < pairs; ++j) {
    for (Eigen::Index r = 0; r < rows; ++r) {
      const cplx h(data(r, 1 + 2 * j), data(r, 2 + 2 * j));
      const double mag = std::abs(h);
      if (!(mag > 0.0))
        throw Error(who + "sample " + std::to_string(r + 1) + " (w = " + num(w_[r]) + ") of column pair " +
                    std::to_string(j + 1) + " has |H| = 0; log-magnitude interpolation needs |H| > 0");
      logmag_[j][r] = std::log(mag);
      const double arg = std::arg(h);
      if (r == 0) {
        phase_[j][r] = arg;
      } else {
        // Unwrap: the smallest phase step between neighbouring samples (the data must resolve
        // the phase, i.e. change by less than pi per step, which any usable FRF does).
        const double step = std::remainder(arg - phase_[j][r - 1], 2.0 * kPi);
        phase_[j][r] = phase_[j][r - 1] + step;
      }
    }
  }

  if (sensor_) {
    if (sensor_->size() != pairs)
      throw Error(who + "sensor row l has " + std::to_string(sensor_->size()) + " entries, but the data has " +
                  std::to_string(pairs) + " DOF column pair(s)");
    if (!sensor_->allFinite()) throw Error(who + "sensor row l is not finite");
  }
  n_ = pairs;
  state_ = pairs > 1 || sensor_.has_value();

  for (double w0 : imaginary_axis_poles)
    if (!std::isfinite(w0) || w0 < 0.0)
      throw Error(who + "imaginary-axis pole frequencies must be finite and >= 0, got " + num(w0));
  std::sort(imaginary_axis_poles.begin(), imaginary_axis_poles.end());
  for (std::size_t k = 1; k < imaginary_axis_poles.size(); ++k)
    if (imaginary_axis_poles[k] == imaginary_axis_poles[k - 1])
      throw Error(who + "imaginary-axis pole at w = " + num(imaginary_axis_poles[k]) + " listed twice");
  poles_.rhp_count = rhp_poles;
  poles_.imaginary_axis = std::move(imaginary_axis_poles);
  poles_.imaginary_axis_order.assign(poles_.imaginary_axis.size(), 1);

  // Grid hints: resonance peaks of every column, merged when they overlap within a bandwidth.
  std::vector<Peak> peaks;
  for (int j = 0; j < pairs; ++j) {
    const std::vector<Peak> p = find_peaks(w_, logmag_[j]);
    peaks.insert(peaks.end(), p.begin(), p.end());
  }
  std::sort(peaks.begin(), peaks.end(), [](const Peak& a, const Peak& b) { return a.w < b.w; });
  for (const Peak& p : peaks) {
    if (!poles_.mode_frequencies.empty()) {
      double& w_last = poles_.mode_frequencies.back();
      double& hw_last = poles_.mode_bandwidths.back();
      if (p.w - w_last <= std::max(p.half_width, hw_last)) {
        if (p.half_width < hw_last) { w_last = p.w; hw_last = p.half_width; }
        continue;
      }
    }
    poles_.mode_frequencies.push_back(p.w);
    poles_.mode_bandwidths.push_back(p.half_width);
  }
}

cplx MeasuredPlant::interpolate(int column, double w) const {
  if (!(w >= w_.front() && w <= w_.back()))
    throw Error("frequency w=" + num(w) + " outside the measured band [" + num(w_.front()) + ", " +
                num(w_.back()) + "] of " + source_);
  // Interval [w_k, w_k+1] holding w (the last one for w = w_N).
  std::size_t k = static_cast<std::size_t>(std::upper_bound(w_.begin(), w_.end(), w) - w_.begin());
  k = std::min(k, w_.size() - 1) - 1;
  const double t = (w - w_[k]) / (w_[k + 1] - w_[k]);
  const std::vector<double>& lm = logmag_[column];
  const std::vector<double>& ph = phase_[column];
  const double logmag = lm[k] + t * (lm[k + 1] - lm[k]);
  const double phase = ph[k] + t * (ph[k + 1] - ph[k]);
  return std::polar(std::exp(logmag), phase);
}

namespace {
// Data exist for s = j w only; H(-j w) = conj(H(j w)) since the plant is real.
double axis_frequency(cplx s, const std::string& source) {
  if (s.real() != 0.0 && std::abs(s.real()) > 1e-12 * std::abs(s))
    throw Error("measured plant " + source + " is known only on the imaginary axis (asked at s = " +
                num(s.real()) + (s.imag() < 0 ? " - " : " + ") + num(std::abs(s.imag())) + "j)");
  return std::abs(s.imag());
}
}  // namespace

Eigen::VectorXcd MeasuredPlant::receptance_column(cplx s) const {
  if (!state_)
    throw Error("measured plant " + source_ + " holds only the output l H b; H b per DOF (needed by "
                "state feedback) is unknown");
  const double w = axis_frequency(s, source_);
  Eigen::VectorXcd h(n_);
  for (int j = 0; j < n_; ++j) h(j) = interpolate(j, w);
  return s.imag() < 0 ? Eigen::VectorXcd(h.conjugate()) : h;
}

cplx MeasuredPlant::output_receptance(cplx s) const {
  const double w = axis_frequency(s, source_);
  cplx y;
  if (!state_) {
    y = interpolate(0, w);
  } else {
    if (!sensor_)
      throw Error("measured plant " + source_ + " has H b per DOF but no sensor row l, so l H b is unknown");
    for (int j = 0; j < n_; ++j) y += (*sensor_)(j) * interpolate(j, w);
  }
  return s.imag() < 0 ? std::conj(y) : y;
}

std::string MeasuredPlant::describe() const {
  std::ostringstream o;
  o << "measured FRF " << source_ << ": " << w_.size() << " samples on [" << num(w_.front()) << ", "
    << num(w_.back()) << "] rad/s, ";
  if (!state_) o << "output data l H b";
  else o << "H b on " << n_ << " DOF" << (sensor_ ? " with sensor row l" : " (no sensor row)");
  o << ", P = " << poles_.rhp_count << " (user-supplied)";
  if (!poles_.imaginary_axis.empty()) {
    o << ", imaginary-axis poles at w =";
    for (double w0 : poles_.imaginary_axis) o << ' ' << num(w0);
  }
  o << ", " << poles_.mode_frequencies.size() << " resonance peak(s)";
  return o.str();
}

}  // namespace receptune
