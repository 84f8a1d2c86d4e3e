#pragma once
// Margins derived from the exact Nyquist report (docs/method.md section 3): the delay margin, and
// the classical margins as ratios sorted by frequency (what allmargin / stability_margins give).
//
// Delay margin: an extra input delay dtau multiplies L by e^{-jw dtau}; |L| and so the gain
// crossovers w_c do not move, the phase at each falls by w_c dtau. The curve first reaches -1 at
//     DM = min over crossovers of (PM_c mod 2 pi) / w_c,
// PM_c = 180 + arg L(j w_c) (the phase margin, wrapped to [0, 360) degrees here). DM = inf when
// |L| < 1 at every frequency (no crossover). For a stable loop, the loop with delay tau + DM has a
// closed-loop pole at j w_c: it is on the stability boundary.
#include <limits>
#include <vector>

#include <receptune/nyquist.hpp>

namespace receptune {

struct DelayMargin {
  double margin = std::numeric_limits<double>::infinity();     ///< s; inf: no gain crossover
  double frequency = std::numeric_limits<double>::quiet_NaN();  ///< rad/s of the crossover attaining it
};

/// From the report's phase margins and their crossover frequencies.
DelayMargin delay_margin(const NyquistReport& report);

/// One margin at one frequency, in the units engineers compare.
struct MarginPoint {
  enum class Kind { Gain, Phase };
  Kind kind;
  double frequency;  ///< rad/s
  double value;      ///< dB (gain) or degrees (phase)
  /// Gain: the factor 10^(dB/20) by which the gain can grow (> 1) or must shrink (< 1) before the
  /// curve passes through -1. Phase: the delay (s) that margin corresponds to, (PM mod 360) / w.
  double ratio;
};

/// Every gain and phase margin of the report, sorted by frequency.
std::vector<MarginPoint> margins_by_frequency(const NyquistReport& report);

}  // namespace receptune
