// The pictures of one verified gain vector (report_pictures.hpp).
#include <receptune/report_pictures.hpp>

#include <algorithm>
#include <cmath>
#include <functional>

#include <receptune/design_plots.hpp>
#include <receptune/error.hpp>
#include <receptune/matrix_plant.hpp>
#include <receptune/output_paths.hpp>

#include "batch_pool.hpp"

namespace receptune {

namespace {

/// One response picture: the scenario simulated again with the series recorded. The horizon drawn
/// ends where the response has settled (twice the 2 % settling time, at least 10 delays and 5 % of
/// the horizon) unless the full horizon is asked for or the response never settles.
bool response_picture(const Loop& loop, const Eigen::VectorXd& theta, SimulationOptions so, bool full,
                      const std::string& title, std::string& svg) {
  so.record = true;
  so.record_every = 1;
  so.record_states = false;  // the picture draws y and u only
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

// The pictures, each drawn by one job (jobs[k] fills slot k, or leaves it empty) and handed to
// `drawn` (if any) by the thread that drew it; the jobs and `beside` (if any, second: after the
// longest picture) run on o.threads threads and the pictures come out in the jobs' order.
std::vector<Picture> draw_pictures(const Problem& problem, const Loop& loop, const Eigen::VectorXd& theta,
                                   const Verification& v, const PictureOptions& o,
                                   const std::function<void(const Picture&)>& drawn, const std::function<void()>& beside) {
  const std::string& title = o.title;
  std::vector<std::function<void(Picture&)>> jobs;
  jobs.push_back([&](Picture& p) { p = {"nyquist.svg", nyquist_svg(v.nyquist, o.ms_target, "Nyquist: " + title)}; });
  jobs.push_back([&](Picture& p) { p = {"bode.svg", bode_svg(v.nyquist, "Bode diagram of L: " + title)}; });
  jobs.push_back([&](Picture& p) {
    p = {"sensitivity.svg", sensitivity_svg(v.nyquist, o.ms_target, v.closed_loop.mt, "Sensitivities: " + title)};
  });
  if (v.roots)
    jobs.push_back([&](Picture& p) {
      p = {"poles.svg", poles_svg(v.roots->dominant, v.roots->essential_abscissa, "Rightmost closed-loop roots: " + title,
                                  loop.plant().poles().all)};
    });
  auto response = [&](const std::string& file, const SimulationOptions& so, const std::string& what) {
    jobs.push_back([&, file, so, what](Picture& p) {
      std::string svg;
      if (response_picture(loop, theta, so, o.full_horizon, what + ": " + title, svg)) p = {file, svg};
    });
  };
  if (dynamic_cast<const MatrixPlant*>(&loop.plant())) {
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
      jobs.push_back([&, other](Picture& p) {
        std::string svg;
        try {
          if (response_picture(loop, theta, other, o.full_horizon, "Regulation from x0: " + title, svg))
            p = {"response_regulation.svg", svg};
        } catch (const Error&) {
          // x0 = v0 = 0 (the simulator refuses it): no regulation scenario to draw
        }
      });
    }
  }
  std::vector<Picture> slot(jobs.size());
  // A picture that fails does not stop the others or `beside` (the run's record): every one is
  // drawn and written that can be, for any thread count, and the first failure (in the parts'
  // order) is raised afterwards.
  const std::size_t extra = beside ? 1 : 0;
  BatchPool pool(std::max(1, o.threads));
  pool.run_one([&] {
    run_every_part(jobs.size() + extra, [&](std::size_t k) {
      if (extra && k == 1) return beside();
      const std::size_t j = k > 1 ? k - extra : k;
      jobs[j](slot[j]);
      if (drawn && !slot[j].file.empty()) drawn(slot[j]);
    });
  });
  std::vector<Picture> out;
  for (Picture& p : slot)
    if (!p.file.empty()) out.push_back(std::move(p));
  return out;
}

}  // namespace

std::vector<Picture> verification_pictures(const Problem& problem, const Loop& loop, const Eigen::VectorXd& theta,
                                           const Verification& v, const PictureOptions& o) {
  return draw_pictures(problem, loop, theta, v, o, {}, {});
}

void write_verification_pictures(const std::filesystem::path& dir, const Problem& problem, const Loop& loop,
                                 const Eigen::VectorXd& theta, const Verification& v, const PictureOptions& o,
                                 const std::function<void()>& beside) {
  draw_pictures(problem, loop, theta, v, o, [&](const Picture& p) { write_text_file(dir / p.file, p.svg); }, beside);
}

}  // namespace receptune
