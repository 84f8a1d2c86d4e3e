#pragma once
// The nonlinear (saturated) simulation path of Simulator (saturation.hpp). Internal header.
#include <Eigen/Dense>

#include <receptune/controller.hpp>
#include <receptune/matrix_plant.hpp>
#include <receptune/simulation.hpp>

namespace receptune {

/// One run of the loop with the actuator saturation o.saturation (active). `output_row`: y = row x.
/// Throws Error for an unusable set-up (bad limits, neutral law without delay, too many steps).
SimulationResult simulate_saturated(const MatrixPlantData& plant, const ControllerStateSpace& law, double tau,
                                    const SimulationOptions& o, const Eigen::RowVectorXd& output_row);

}  // namespace receptune
