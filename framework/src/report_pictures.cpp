// The pictures of one verified gain vector (report_pictures.hpp).
#include <receptune/report_pictures.hpp>

#include <algorithm>
#include <cmath>

#include <receptune/design_plots.hpp>
#include <receptune/error.hpp>
#include <receptune/matrix_plant.hpp>

namespace receptune {

namespace {

/// One response picture: the scenario simulated again with the series recorded. The horizon drawn
/// ends where the response has settled (twice the 2 % settling time, at least 10 delays and 5 % of
/// the horizon) unless the full horizon is asked for or the response never settles.
bool response_picture(const Loop& loop, const Eigen::VectorXd& theta, SimulationOptions so, bool full,
                      const std::string& title, std::string& svg) {
  so.record = true;
  so.record_every = 1;
  Simulator sim(loop, so);
  const SimulationResult res = sim.simulate(theta);
  if (!res.series) return false;
  const TimeSeries& ts = *res.series;
  double t_end = so.horizon;
  const TimeIndices& ix = res.indices;
  if (!full && ix.settled && !ix.diverged)
    t_end = std::min(so.horizon, std::max({2.0 * ix.settling_time, 10.0 * loop.delay(), 0.05 * so.horizon}));
  std::size_t count = 0;
  while (count < ts.t.size() && ts.t[count] <= t_end * (1.0 + 1e-12)) ++count;
  // Thin the series to at most ~4000 points for the picture.
  const std::size_t stride = std::max<std::size_t>(1, count / 4000);
  std::vector<double> t, y, u, r;
  for (std::size_t i = 0; i < count; i += stride) {
    t.push_back(ts.t[i]);
    y.push_back(ts.y[i]);
    u.push_back(ts.u[i]);
    r.push_back(ts.r[i]);
  }
  const bool tracking = so.scenario == Scenario::Tracking;
  std::string what = title;
  if (t_end < so.horizon) what += " (first " + std::to_string(static_cast<long>(std::ceil(t_end))) + " s of " +
                                  std::to_string(static_cast<long>(std::round(so.horizon))) + " s)";
  svg = response_svg(t, {y}, {"y = l x (" + to_string(so.scenario) + ")"}, u, tracking ? &r : nullptr, what);
  return true;
}

}  // namespace

std::vector<Picture> verification_pictures(const Problem& problem, const Loop& loop, const Eigen::VectorXd& theta,
                                           const Verification& v, const PictureOptions& o) {
  std::vector<Picture> out;
  const std::string& title = o.title;
  out.push_back({"nyquist.svg", nyquist_svg(v.nyquist, o.ms_target, "Nyquist: " + title)});
  out.push_back({"bode.svg", bode_svg(v.nyquist, "Bode diagram of L: " + title)});
  out.push_back({"sensitivity.svg", sensitivity_svg(v.nyquist, o.ms_target, v.closed_loop.mt, "Sensitivities: " + title)});
  if (v.roots)
    out.push_back({"poles.svg", poles_svg(v.roots->dominant, v.roots->essential_abscissa,
                                          "Rightmost closed-loop roots: " + title, loop.plant().poles().all)});
  if (!dynamic_cast<const MatrixPlant*>(&loop.plant())) return out;
  auto response = [&](const std::string& file, const SimulationOptions& so, const std::string& what) {
    std::string svg;
    if (response_picture(loop, theta, so, o.full_horizon, what + ": " + title, svg)) out.push_back({file, svg});
  };
  const SimulationOptions& so = o.scenario;
  response("response.svg", so, "Response");
  // The other practical view: the load-disturbance response of every design, and the setpoint
  // (or regulation) response of a load-optimised design.
  SimulationOptions other = so;
  if (so.scenario != Scenario::Load) {
    other = simulation_options_for(problem, Scenario::Load);
    other.setpoint = so.setpoint;
    response("response_load.svg", other, "Load step at the plant input");
  } else if (loop.controller().feedback() == Feedback::Output) {
    other = simulation_options_for(problem, Scenario::Tracking);
    other.setpoint = so.setpoint;
    response("response_tracking.svg", other, "Setpoint step");
  } else {
    other = simulation_options_for(problem, Scenario::Regulation);
    other.setpoint = so.setpoint;
    try {
      response("response_regulation.svg", other, "Regulation from x0");
    } catch (const Error&) {
      // x0 = v0 = 0 (the simulator refuses it): no regulation scenario to draw
    }
  }
  return out;
}

}  // namespace receptune
