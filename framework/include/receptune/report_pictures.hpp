#pragma once
// The set of pictures of one verified gain vector, shared by `design` (DIR/*.svg) and
// `analyze --plots DIR`: nyquist.svg, bode.svg, sensitivity.svg, poles.svg (matrix plants) and the
// time responses (response.svg for the scenario; response_load.svg, or for a load scenario the
// setpoint/regulation response). Each is built by design_plots.hpp; verification_pictures returns
// them, write_verification_pictures writes them.
#include <filesystem>
#include <functional>
#include <string>
#include <vector>

#include <receptune/loop.hpp>
#include <receptune/problem.hpp>
#include <receptune/simulation.hpp>
#include <receptune/verification.hpp>

namespace receptune {

struct Picture {
  std::string file;  ///< file name, e.g. "bode.svg"
  std::string svg;   ///< the complete SVG document
};

struct PictureOptions {
  double ms_target = 2.0;
  /// The scenario of response.svg (horizon, derivative on, x0 ...).
  SimulationOptions scenario;
  /// Draw the responses over the whole horizon; otherwise up to where they have settled.
  bool full_horizon = false;
  /// Common title suffix, e.g. "mass_spring_1dof / PID / ga".
  std::string title;
  /// Threads that draw the pictures (each picture on one; the same pictures for any count).
  int threads = 1;
};

/// The verification must carry the Nyquist curve (NyquistOptions::keep_curve).
std::vector<Picture> verification_pictures(const Problem& problem, const Loop& loop, const Eigen::VectorXd& theta,
                                           const Verification& v, const PictureOptions& options);
/// The same pictures written to the folder `dir` (DIR/nyquist.svg, ...), each by the thread that
/// drew it as soon as it is drawn; `beside` (if any: e.g. writing the run's other files; it must
/// share no mutable state with the drawing) runs as one more job on the same threads. Throws
/// Error naming a file that cannot be written (the exception of the lowest job that threw).
void write_verification_pictures(const std::filesystem::path& dir, const Problem& problem, const Loop& loop,
                                 const Eigen::VectorXd& theta, const Verification& v, const PictureOptions& options,
                                 const std::function<void()>& beside = {});

}  // namespace receptune
