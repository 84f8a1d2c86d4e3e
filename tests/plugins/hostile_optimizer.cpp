// Test plugin "hostile": an optimizer that breaks the gate's contract in the way its option
// `mode` names, after `after` well-behaved evaluations (tests/test_hostile_optimizer.cpp):
//   empty            asks for a point with no coordinates
//   wrong_size       asks for a point with dimension + 3 coordinates
//   nan / inf        asks for a point with a NaN / +inf coordinate
//   batch_wrong_size a batch with one point of the wrong size
//   ignores_stop     swallows every exception of the gate and keeps asking (100,050 times)
//   best_outside     returns a best point outside the box
//   best_wrong_size  returns a best point of the wrong size
//   throws_int       throws an int
//   hangs            never returns and never calls the gate again (the watchdog's case)
//   naps             well-behaved but slow: 3 evaluations, each followed by 0.2 s of its thread's
//                    CPU time spent outside the gate, announced by creating the file named by the
//                    environment variable HOSTILE_NAPS_MARK if set (a process stopped and
//                    continued during it must not be taken as hung)
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <ctime>
#include <limits>
#include <thread>

#include <receptune/plugin.hpp>
#include <receptune/sdk.hpp>

namespace {

using namespace receptune;

// CPU seconds of the calling thread: they do not advance while the process is stopped.
double thread_seconds() {
  timespec t{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &t);
  return static_cast<double>(t.tv_sec) + 1e-9 * static_cast<double>(t.tv_nsec);
}

struct HostileOptions {
  std::string mode = "empty";
  long after = 3;
  void describe(sdk::OptionTable& t) {
    t.choice("mode", mode, {"empty", "wrong_size", "nan", "inf", "batch_wrong_size", "ignores_stop", "best_outside",
                            "best_wrong_size", "throws_int", "hangs", "naps"});
    t.integer("after", after, [](long v) { return v >= 0 && v <= 1000; }, "an integer in [0, 1000]");
  }
};

class Hostile final : public sdk::TabledOptimizer<HostileOptions> {
 public:
  std::string name() const override { return "hostile"; }
  std::string description() const override { return "breaks the gate's contract (test plugin)"; }
  OptimizationResult minimize(Tracker& tracker) override {
    const std::string& mode = options_.mode;
    const int n = tracker.dimension();
    const Eigen::VectorXd centre = 0.5 * (tracker.lower() + tracker.upper());
    for (long k = 0; k < options_.after; ++k) tracker.evaluate(centre);
    if (mode == "empty") tracker.evaluate(Eigen::VectorXd());
    if (mode == "wrong_size") tracker.evaluate(Eigen::VectorXd::Zero(n + 3));
    if (mode == "nan" || mode == "inf") {
      Eigen::VectorXd x = centre;
      x[n - 1] = mode == "nan" ? std::numeric_limits<double>::quiet_NaN() : std::numeric_limits<double>::infinity();
      tracker.evaluate(x);
    }
    if (mode == "batch_wrong_size") {
      std::vector<Evaluation> e;
      tracker.evaluate_batch({centre, Eigen::VectorXd::Zero(n + 1), centre}, e);
    }
    if (mode == "ignores_stop") {
      for (long k = 0; k < 100050; ++k) {
        try {
          tracker.evaluate(centre);
        } catch (...) {
        }
      }
      return tracker.result("finished, it says", RunStatus::converged);
    }
    if (mode == "throws_int") throw 7;
    if (mode == "hangs")
      for (;;) std::this_thread::sleep_for(std::chrono::seconds(1));
    if (mode == "naps")
      for (int k = 0; k < 3; ++k) {
        tracker.evaluate(centre);
        const double until = thread_seconds() + 0.2;
        if (const char* mark = std::getenv("HOSTILE_NAPS_MARK"))
          if (std::FILE* f = std::fopen(mark, "w")) std::fclose(f);
        while (thread_seconds() < until) {
        }
      }
    OptimizationResult r = tracker.result("done, it says", RunStatus::converged);
    if (mode == "best_outside") r.best = tracker.upper() + Eigen::VectorXd::Ones(n);
    if (mode == "best_wrong_size") r.best = Eigen::VectorXd::Zero(n + 2);
    return r;
  }
};

}  // namespace

RECEPTUNE_PLUGIN(registrar) {
  registrar.add_optimizer<Hostile>("hostile", "breaks the gate's contract (test plugin)");
}
