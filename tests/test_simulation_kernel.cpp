// The time-domain index kernel's optional cut-off (simulation.hpp, IndexCutoff): a run that
// completes is bit-identical to one without it, a run cut off has provably exceeded the bound.
#include <gtest/gtest.h>

#include <cmath>
#include <memory>

#include <receptune/error.hpp>
#include <receptune/problem.hpp>
#include <receptune/simulation.hpp>

#include "test_support.hpp"

using namespace receptune;
using testing_support::ctrl;

namespace {

Eigen::VectorXd published(const Problem& p, const std::string& controller) {
  for (const auto& d : p.published)
    if (d.controller == controller)
      return Eigen::Map<const Eigen::VectorXd>(d.gains.data(), static_cast<Eigen::Index>(d.gains.size()));
  return {};
}

}  // namespace

TEST(SimulationKernel, CutOffNeverChangesACompletedRunAndStopsAProvablyWorseOne) {
  using Index = IndexCutoff::Index;
  for (const char* name : {"two_dof_colocated_tau5", "unstable_two_dof_tau05", "mass_spring_1dof"}) {
    const Problem problem = load_problem(name);
    const std::string c = std::string(name) == "mass_spring_1dof" ? "RD" : "PID";
    Loop loop(problem.plant, ctrl(c), problem.delay);
    Simulator sim(loop, simulation_options_for(problem, default_scenario(loop.controller())));
    const Eigen::VectorXd g = published(problem, c);
    ASSERT_GT(g.size(), 0) << name;
    const SimulationResult full = sim.simulate(g);
    ASSERT_FALSE(full.indices.diverged) << name;
    for (Index index : {Index::IAE, Index::ISE, Index::ITAE, Index::ITSE}) {
      const auto value = [&](const TimeIndices& t) {
        return index == Index::IAE ? t.iae : index == Index::ISE ? t.ise : index == Index::ITAE ? t.itae : t.itse;
      };
      const double J = value(full.indices);
      ASSERT_GT(J, 0.0);
      // Above the final value: the run completes, every reported figure bit for bit the same.
      const SimulationResult kept = sim.simulate(g, IndexCutoff{index, 1.01 * J});
      EXPECT_FALSE(kept.cut_off);
      EXPECT_EQ(kept.steps, full.steps);
      EXPECT_EQ(kept.indices.iae, full.indices.iae);
      EXPECT_EQ(kept.indices.ise, full.indices.ise);
      EXPECT_EQ(kept.indices.itae, full.indices.itae);
      EXPECT_EQ(kept.indices.itse, full.indices.itse);
      EXPECT_EQ(kept.indices.overshoot, full.indices.overshoot);
      EXPECT_EQ(kept.indices.settling_time, full.indices.settling_time);
      EXPECT_EQ(kept.indices.peak_control, full.indices.peak_control);
      // Below it: stopped early, with a partial value that exceeds the bound and cannot exceed
      // the full run's (the index never decreases).
      const SimulationResult cut = sim.simulate(g, IndexCutoff{index, 0.5 * J});
      EXPECT_TRUE(cut.cut_off) << name;
      EXPECT_LT(cut.steps, full.steps);
      EXPECT_GT(value(cut.indices), 0.5 * J);
      EXPECT_LE(value(cut.indices), J * (1 + 1e-12));
      EXPECT_LT(cut.indices.stop_time, sim.options().horizon);
    }
    // A bound at the divergence penalty proves nothing (a diverging run reports the penalty).
    EXPECT_FALSE(sim.simulate(g, IndexCutoff{Index::IAE, sim.options().divergence_penalty}).cut_off);
    EXPECT_THROW(sim.simulate(g, IndexCutoff{Index::IAE, std::nan("")}), Error);
  }
}
