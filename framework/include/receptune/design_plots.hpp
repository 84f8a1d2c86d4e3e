#pragma once
// The pictures of a design (nyquist.svg, response.svg, poles.svg) and of a benchmark
// (convergence-<problem>.svg), built on svg_plot.hpp. Each returns a complete SVG 1.1
// document as a string; the caller writes it to a file.
#include <complex>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include <receptune/nyquist.hpp>

namespace receptune {

/// Two panels side by side. Left: the whole picture - L(jw) for w > 0 from r.w / r.curve (needs
/// NyquistOptions::keep_curve), its mirror w < 0 dashed and lighter, the unit circle, the Ms circle
/// (centre -1, radius 1 / ms_target) and -1, in a window that holds the region around -1 and every
/// finite resonance loop (|L| up to 1e3) but not the branches that run off to infinity (PID
/// integrator, undamped modes), which are clipped. Right: a zoom on the box of half-width
/// 2.5 / ms_target around -1, with the closest point of the curve to -1 (at r.w_min_distance)
/// marked and joined to -1. Equal aspect on both: the circles are circles.
/// ms_target <= 1 or not finite: the achieved r.ms is used for the circle (if finite > 1).
std::string nyquist_svg(const NyquistReport& r, double ms_target, const std::string& title);

/// Bode diagram of L(jw) from the report's curve (needs NyquistOptions::keep_curve): |L| in dB
/// above, the continuous (unwrapped) phase in degrees below, on one logarithmic frequency axis
/// "ω [rad/s]". Every gain crossover (|L| = 1, r.phase_margin_frequencies) is a vertical line with
/// its phase margin; every phase crossover (arg L = -180 mod 360, r.gain_margin_frequencies) a
/// marker with its gain margin. Long curves are thinned for the picture, never the crossovers.
std::string bode_svg(const NyquistReport& r, const std::string& title);

/// |S| = |1/(1 + L)| and |T| = |L/(1 + L)| in dB against frequency (log axis) from the report's
/// curve, with horizontal lines at the achieved Ms (r.ms), the target Ms (when finite > 1) and the
/// achieved Mt (when finite), each labelled with its value.
std::string sensitivity_svg(const NyquistReport& r, double ms_target, double mt, const std::string& title);

/// Two stacked panels on the same time axis "t [s]": the outputs (one line each, labelled;
/// plus the reference dashed, if given) above, the control effort u below. Every vector must have
/// t.size() entries; outputs.size() == output_labels.size().
std::string response_svg(const std::vector<double>& t, const std::vector<std::vector<double>>& outputs,
                         const std::vector<std::string>& output_labels, const std::vector<double>& u,
                         const std::vector<double>* reference, const std::string& title);

/// Closed-loop roots in the complex plane as 'x'. Pass one root of each conjugate pair (either
/// sign of the imaginary part, e.g. Verification::Roots::dominant); both s and conj(s) are drawn.
/// The imaginary axis is highlighted, the essential-spectrum abscissa (neutral structures) is a
/// vertical dashed line when given, and light rays through the origin mark damping ratios 0.05,
/// 0.1 and 0.3.
/// With `open_loop` poles (plant modes) they are drawn as 'o', and a second panel zooms on the
/// structural modes: the band |Im s| <= 1.3 max |Im| of the open-loop poles.
std::string poles_svg(const std::vector<std::complex<double>>& roots, std::optional<double> essential_abscissa,
                      const std::string& title, const std::vector<std::complex<double>>& open_loop = {});

/// Best-so-far objective against evaluations, one stepped line per optimizer (labels[i] names
/// series[i]; each series is (evaluations, best-so-far) pairs in increasing evaluations). The y axis
/// is logarithmic when every finite value is positive and they span more than two decades.
std::string convergence_svg(const std::string& title, const std::vector<std::string>& labels,
                            const std::vector<std::vector<std::pair<double, double>>>& series);

}  // namespace receptune
