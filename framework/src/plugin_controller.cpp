#include "plugin_controller.hpp"

#include <cmath>
#include <exception>
#include <sstream>
#include <utility>

#include <receptune/error.hpp>

#include "number_text.hpp"

namespace receptune::detail {

namespace {

class PluginController final : public Controller {
 public:
  PluginController(std::unique_ptr<Controller> inner, std::string origin)
      : inner_(std::move(inner)), origin_(std::move(origin)) {}

  std::string name() const override { return call("name", [&] { return inner_->name(); }); }
  std::string description() const override { return call("description", [&] { return inner_->description(); }); }
  Feedback feedback() const override { return call("feedback", [&] { return inner_->feedback(); }); }
  std::vector<std::string> parameter_names(int dofs) const override {
    return call("parameter_names", [&] { return inner_->parameter_names(dofs); });
  }
  Eigen::RowVectorXcd transfer(cplx s, const Eigen::VectorXd& theta, int dofs) const override {
    Eigen::RowVectorXcd c = call("transfer", [&] { return inner_->transfer(s, theta, dofs); });
    if (s != cplx(0.0) && !c.allFinite()) refuse_transfer(s);
    return c;
  }
  cplx output_transfer(cplx s, const Eigen::VectorXd& theta, int dofs) const override {
    const cplx c = call("output_transfer", [&] { return inner_->output_transfer(s, theta, dofs); });
    if (s != cplx(0.0) && !(std::isfinite(c.real()) && std::isfinite(c.imag()))) refuse_transfer(s);
    return c;
  }
  void output_transfer_on_axis(const double* w, int n, const Eigen::VectorXd& theta, int dofs, double* re,
                               double* im) const override {
    call("output_transfer_on_axis", [&] { inner_->output_transfer_on_axis(w, n, theta, dofs, re, im); });
    for (int i = 0; i < n; ++i)
      if (w[i] != 0.0 && !(std::isfinite(re[i]) && std::isfinite(im[i]))) refuse_transfer(cplx(0.0, w[i]));
  }
  bool linear_in_gains() const override { return call("linear_in_gains", [&] { return inner_->linear_in_gains(); }); }
  int integrators(const Eigen::VectorXd& theta) const override {
    const int k = call("integrators", [&] { return inner_->integrators(theta); });
    if (k < 0) fail("integrators() returned " + std::to_string(k) + " (a count of poles at s = 0 is >= 0)");
    return k;
  }
  bool neutral() const override { return call("neutral", [&] { return inner_->neutral(); }); }
  std::optional<double> high_frequency_gain(const Plant& plant, const Eigen::VectorXd& theta) const override {
    const std::optional<double> g = call("high_frequency_gain", [&] { return inner_->high_frequency_gain(plant, theta); });
    if (g && !(std::isfinite(*g) && *g >= 0.0))
      fail("high_frequency_gain() returned " + exact_number(*g) + " (|L(j inf)| is a finite number >= 0)");
    return g;
  }
  ControllerStateSpace time_law(const Plant& plant, const Eigen::VectorXd& theta,
                                const SetpointWeights& weights) const override {
    return call("time_law", [&] { return inner_->time_law(plant, theta, weights); });
  }
  void default_bounds(int dofs, Eigen::VectorXd& lower, Eigen::VectorXd& upper) const override {
    call("default_bounds", [&] { inner_->default_bounds(dofs, lower, upper); });
    check_box("default_bounds", dofs, lower, upper);
  }
  void default_box(const PlantScale& scale, int dofs, Eigen::VectorXd& lower, Eigen::VectorXd& upper) const override {
    call("default_box", [&] { inner_->default_box(scale, dofs, lower, upper); });
    check_box("default_box", dofs, lower, upper);
  }
  std::string default_box_rule() const override {
    return call("default_box_rule", [&] { return inner_->default_box_rule(); });
  }
  void validate(const Eigen::VectorXd& theta) const override {
    call("validate", [&] { inner_->validate(theta); });
  }
  void configure(const std::string& options) override {
    call("configure", [&] { inner_->configure(options); });
  }
  std::optional<PidForm> pid_form(const Eigen::VectorXd& theta) const override {
    return call("pid_form", [&] { return inner_->pid_form(theta); });
  }
  std::string bounds_name() const override { return call("bounds_name", [&] { return inner_->bounds_name(); }); }

 private:
  // The structure's name for messages; its own name() may be what throws.
  std::string who() const {
    std::string n;
    try {
      n = inner_->name();
    } catch (...) {
      n = "?";
    }
    return "controller " + n + " (plugin " + origin_ + ")";
  }
  [[noreturn]] void fail(const std::string& what) const { throw Error(who() + ": " + one_line(what)); }
  [[noreturn]] void refuse_transfer(cplx s) const {
    fail("transfer() returned a value that is not a finite number at s = " + exact_number(s.real()) + " + " +
         exact_number(s.imag()) + "j");
  }
  void check_box(const char* fn, int dofs, const Eigen::VectorXd& lower, const Eigen::VectorXd& upper) const {
    const Eigen::Index p = parameter_count(dofs);
    if (lower.size() != p || upper.size() != p)
      fail(std::string(fn) + "() returned " + std::to_string(lower.size()) + " lower and " +
           std::to_string(upper.size()) + " upper bounds, expected " + std::to_string(p));
    for (Eigen::Index k = 0; k < p; ++k)
      if (!(std::isfinite(lower[k]) && std::isfinite(upper[k]) && lower[k] <= upper[k]))
        fail(std::string(fn) + "() returned the bounds [" + exact_number(lower[k]) + ", " + exact_number(upper[k]) +
             "] for gain " + std::to_string(k + 1) + " (finite, lower <= upper)");
  }
  // Runs one call into the plugin: receptune::Error passes unchanged, anything else is named.
  template <class F>
  auto call(const char* fn, F&& f) const -> decltype(f()) {
    try {
      return f();
    } catch (const Error&) {
      throw;
    } catch (const std::exception& e) {
      fail(std::string(fn) + "() threw: " + e.what());
    } catch (...) {
      fail(std::string(fn) + "() threw an exception that is not a std::exception");
    }
  }

  std::unique_ptr<Controller> inner_;
  std::string origin_;
};

}  // namespace

std::unique_ptr<Controller> guard_plugin_controller(std::unique_ptr<Controller> inner, const std::string& origin) {
  if (!inner) return inner;
  return std::make_unique<PluginController>(std::move(inner), origin);
}

}  // namespace receptune::detail
