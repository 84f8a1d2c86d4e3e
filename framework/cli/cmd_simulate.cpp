// `receptune simulate`: exact time-domain simulation of the delayed closed loop (method.md
// section 6) and its performance indices; optionally the time series as CSV.
#include <cstdio>
#include <fstream>
#include <iomanip>
#include <iostream>

#include "cli.hpp"
#include <receptune/bench/requests.hpp>

namespace receptune::cli {
namespace {

void write_csv(const std::string& path, const TimeSeries& ts, int n) {
  std::ofstream f(path);
  if (!f) throw Error("cannot write " + path);
  f << "t,r,y,e,u,w";
  for (int i = 1; i <= n; ++i) f << ",x" << i;
  for (int i = 1; i <= n; ++i) f << ",xdot" << i;
  f << "\n" << std::setprecision(12);
  for (size_t k = 0; k < ts.t.size(); ++k) {
    f << ts.t[k] << ',' << ts.r[k] << ',' << ts.y[k] << ',' << ts.e[k] << ',' << ts.u[k] << ',' << ts.w[k];
    for (int i = 0; i < n; ++i) f << ',' << ts.x[k][i];
    for (int i = 0; i < n; ++i) f << ',' << ts.xdot[k][i];
    f << '\n';
  }
  if (!f) throw Error("error while writing " + path);
}

int run_simulate(const std::vector<std::string>& argv) {
  Args a = parse_args(argv,
                      {"controller", "gains", "ms", "derivative-on", "setpoint-weights", "horizon", "scenario", "csv", "steps-per-delay",
                       "output-row", "record-every", "saturation", "anti-windup"},
                      {"json"});
  Setup s = make_setup(a);
  const Eigen::VectorXd theta = gains_from_args(a, *s.loop);
  bench::SimulationRequest r;
  r.scenario = a.get_or("scenario", "");
  r.derivative_on = a.get("derivative-on");
  r.setpoint_weights = a.get("setpoint-weights");
  r.horizon = a.number("horizon");
  r.steps_per_delay = a.integer("steps-per-delay");
  if (auto row = a.get("output-row")) {
    const std::vector<double> v = parse_number_list(*row, "--output-row");
    r.output_row = Eigen::Map<const Eigen::VectorXd>(v.data(), static_cast<Eigen::Index>(v.size()));
  }
  const auto csv = a.get("csv");
  r.record = csv.has_value();
  r.record_every = a.integer("record-every");
  r.saturation = a.get("saturation");
  r.anti_windup = a.get("anti-windup");
  const SimulationOptions o = bench::simulation_options(s.problem, *s.controller, r);
  const Scenario sc = o.scenario;
  Simulator sim(*s.loop, o);
  const SimulationResult res = sim.simulate(theta);
  const TimeIndices& ix = res.indices;
  const int n = s.problem.plant->dofs();
  const bool output = s.controller->feedback() == Feedback::Output;
  if (csv) write_csv(*csv, *res.series, n);

  if (a.has("json")) {
    nlohmann::json j = bench::simulation_json(s.problem, *s.loop, theta, o, res);
    if (csv) j["csv"] = *csv;
    std::cout << j.dump(2) << "\n";
    return 0;
  }
  std::cout << "problem " << s.problem.name << ", controller " << s.controller->name() << ", delay "
            << s.problem.delay << " s\n"
            << "scenario " << to_string(sc) << " over " << o.horizon << " s";
  if (output)
    std::cout << ", setpoint weights b = " << o.setpoint.b << ", c = " << o.setpoint.c
              << (o.setpoint.c == 0.0 ? " (derivative on the measurement)" : o.setpoint.c == 1.0 ? " (derivative on the error)" : "");
  std::cout << ", step " << res.step << " s";
  if (res.steps_per_delay > 0) std::cout << " (" << res.steps_per_delay << " per delay)";
  std::cout << "\n";
  if (ix.diverged) {
    std::cout << "DIVERGED at t = " << ix.stop_time << " s: every index is the penalty " << ix.iae << "\n";
  } else {
    const char* quantity = sc == Scenario::Tracking ? "e = r - y" : "y";
    std::cout << std::setprecision(7) << "  IAE   " << ix.iae << "   (integrals of " << quantity << ")\n"
              << "  ISE   " << ix.ise << "\n"
              << "  ITAE  " << ix.itae << "\n"
              << "  ITSE  " << ix.itse << "\n"
              << "  overshoot      " << ix.overshoot << " %\n"
              << "  settling (2%)  " << (ix.settled ? std::to_string(ix.settling_time) + " s" : "not settled within the horizon")
              << "\n"
              << "  peak |u|       " << ix.peak_control << (ix.impulsive_control ? "  (plus reference impulses)" : "")
              << "\n"
              << "  peak |y - target| " << ix.peak_output << (sc == Scenario::Tracking ? " (max |e|)" : "") << "\n"
              << "  peak |y|       " << ix.peak_y << "\n"
              << "  y(T) = " << ix.final_value << ", steady-state error " << ix.steady_state_error << "\n";
  }
  if (csv) std::cout << "time series written to " << *csv << " (" << res.series->t.size() << " rows)\n";
  return 0;
}

}  // namespace
RECEPTUNE_CLI_COMMAND(simulate_cmd, "simulate", "exact time-domain simulation with the delay (IAE, ISE, ...)",
                      "usage: receptune simulate PROBLEM --controller NAME --gains v1,v2,...\n"
                      "                          [--scenario tracking|regulation|load] [--horizon T]\n"
                      "                          [--derivative-on measurement|error] [--setpoint-weights b,c] [--csv out.csv]\n"
                      "                          [--record-every K] [--steps-per-delay M] [--output-row l1,..,ln]\n"
                      "                          [--saturation U|lo,hi [--anti-windup none|clamping|back-calculation[:Tt]]]\n"
                      "                          [--json]\n\n"
                      "Simulates the delayed closed loop exactly (matrix exponentials, the delay a whole\n"
                      "number of steps, no Pade) and prints IAE, ISE, ITAE, ITSE, overshoot (%), 2% settling\n"
                      "time, peak |u| and the final value.\n"
                      "Scenarios: tracking (unit step r, x(0) = 0; default for PID/PIDA), regulation (r = 0 from\n"
                      "the problem's x0, v0; default for RE/RD), load (unit step disturbance at the plant input,\n"
                      "r = 0). The horizon defaults to the problem's tracking/regulation horizon.\n"
                      "The output is y = l x (the problem's sensor) unless --output-row is given.\n"
                      "--csv writes t,r,y,e,u,w,x1..xn,xdot1..xdotn (u: controller output, w = u(t - tau) + d:\n"
                      "plant input). A diverging loop stops early and reports the documented penalty.\n"
                      "--saturation limits the actuator, w = sat(u(t - tau)) + d, simulated by a separate RK4 path\n"
                      "with the anti-windup of the integrator (docs/method.md section 6); peak |u| is then the\n"
                      "applied control.\n",
                      run_simulate);
}  // namespace receptune::cli
