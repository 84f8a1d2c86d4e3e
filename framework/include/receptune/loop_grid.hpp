#pragma once
// The fast path of the design loop (method.md sections 2 and 8): L(s; theta) = phi(s)^T theta, so
// the regressor phi(jw_i) is computed once per problem on a fixed grid, and assessing a candidate
// costs one complex mat-vec and one pass over the grid (no allocation, reusable Workspace).
// The grid is refined until every regressor component is smooth (angle and relative-magnitude
// steps below NyquistOptions thresholds), with exact extra points around the indentations.
// The assessment kernel needs no transcendental function per point: the regressor is stored as
// structure of arrays (real and imaginary parts, one column per gain) so the mat-vec and the
// squared distances |1 + L|^2 vectorise; the winding number of each segment is the change of the
// principal argument between its ends plus one turn per chord that crosses the negative real axis
// of 1 + L (see polyline_turns); only the minimum's neighbourhood is refined (cubic
// interpolation, safeguarded Newton). Indentations use the same formulas as the exact analysis
// (nyquist.hpp). Search results are always re-checked by the exact analysis (verification.hpp).
#include <vector>

#include <receptune/loop.hpp>
#include <receptune/nyquist.hpp>

namespace receptune {

struct LoopGridOptions {
  NyquistOptions nyquist;           ///< angle / magnitude thresholds used for the refinement
  /// Box of the search: it bounds |L| over every candidate, which fixes the top of the grid.
  Eigen::VectorXd lower, upper;
  int max_points = 20000;
};

/// Fast assessment of one gain vector on the grid.
struct GridAssessment {
  bool stable = false;
  int encirclements_ccw = 0;
  double winding_residual = 0.0;
  double min_distance = 0.0;        ///< min_i |1 + L(jw_i)| (and 1 - |L(j inf)| for neutral loops)
  int argmin = -1;                  ///< grid index of the minimum (-1: the neutral tail)
  double high_frequency_gain = 0.0; ///< |L(j inf)| (0 for strictly proper loops)
  /// Most negative real part among the crossings of the real axis (sign changes of Im L with
  /// Re L < 0), +inf when none. Used by F1/F2 (method.md section 5).
  double leftmost_real_crossing = 0.0;
  /// Re L at the crossing of the real axis nearest to -1 (smallest |Re L + 1|), +inf when none.
  /// Used by F1/F2 for open-loop unstable plants (method.md section 5).
  double nearest_real_crossing = 0.0;
  /// sup |L| on the samples above the delay-resolved band (0 when the grid reaches the loop's
  /// roll-off). >= 1: the winding there is not determined and the candidate is not stable, as in
  /// the exact analysis (docs/method.md section 3); below 1 it bounds min |1 + L| from below.
  double unresolved_gain = 0.0;
};

class LoopGrid {
 public:
  /// Linear structures get the regressor fast path. Structures that are not linear in their
  /// gains (e.g. PIDF's derivative filter constant) get the same grid, refined on the loop at
  /// probe gain vectors of the box (the box corners must be admissible gains), and each
  /// assessment evaluates L(jw_i; theta): for output feedback as -C(jw_i; theta) times the plant
  /// part cached on the grid (Controller::output_transfer, no plant evaluation), otherwise
  /// directly (slower).
  LoopGrid(std::shared_ptr<const Loop> loop, const LoopGridOptions& options);

  const Loop& loop() const { return *loop_; }
  int size() const { return static_cast<int>(w_.size()); }
  int gains() const { return p_; }
  const std::vector<double>& frequencies() const { return w_; }
  /// True when the regressor fast path is available (controller linear in its gains).
  bool linear() const { return linear_; }
  /// Regressor on the grid: row i is phi(jw_i)^T (size() x gains()); empty when !linear().
  const Eigen::MatrixXcd& regressor() const { return phi_; }
  /// Limit of phi(jw) e^{jw tau} as w -> inf (neutral loops; zero otherwise).
  const Eigen::VectorXcd& high_frequency_regressor() const { return phi_inf_; }

  /// Last grid index of each segment (segments are separated by indentations: no step of the
  /// winding count joins two segments).
  const std::vector<int>& segment_ends() const { return segment_end_; }

  /// Per-thread scratch space (sized once).
  struct Workspace {
    Eigen::VectorXcd theta;
    Eigen::VectorXd re, im, d2;  ///< Re L, Im L on the grid; d2: min |1 + L|^2 per block of 16 samples
    /// L(jw_i) of the last assessment as complex numbers (gradients, closed-loop gains): copied
    /// from re and im on the first call after each assessment (the kernel itself does not need it).
    const Eigen::VectorXcd& L();

   private:
    friend class LoopGrid;
    Eigen::VectorXcd L_;
    bool L_current_ = false;
  };
  Workspace make_workspace() const;

  /// Fills `out`, and ws.re, ws.im, ws.d2 (ws.L() on demand). No allocation.
  void assess(const Eigen::VectorXd& theta, Workspace& ws, GridAssessment& out) const;

 private:
  struct Indentation {
    int before, after;  ///< grid indices of the samples on each side (-1: mirror of `after`)
    int order_probe;    ///< row of phi_probe_ holding phi at 2 eps beyond `after`
  };
  bool crosses_indentation(Eigen::Index first, Eigen::Index last) const;
  std::shared_ptr<const Loop> loop_;
  int p_ = 0;
  std::vector<double> w_;
  std::vector<int> segment_end_;       ///< last index of each segment
  std::vector<Indentation> indentations_;
  bool origin_indentation_ = false;
  Eigen::MatrixXcd phi_, phi_probe_;
  std::vector<double> phi_re_, phi_im_;  ///< phi_ by columns: entry (i, k) at k * size() + i
  double refine_min(const Workspace& ws, int i, double dmin) const;
  Eigen::VectorXcd phi_inf_;
  bool neutral_ = false;
  bool linear_ = true;
  std::vector<double> probe_w_;  ///< frequencies of the indentation probes (non-linear path)
  /// Samples above the delay-resolved band, up to the roll-off (empty when the grid reaches it):
  /// only |L| is used there (tail_phi_ rows: phi; non-linear path: L evaluated at tail_w_).
  std::vector<double> tail_w_;
  Eigen::MatrixXcd tail_phi_;
  double unresolved_gain(const Eigen::VectorXd& theta, const Workspace& ws) const;
  // Non-linear output feedback: the plant part g_i (delay included) and the frequency at which the
  // controller is evaluated, per grid point and per probe; L_i = -C(j wc_i; theta) g_i.
  std::vector<cplx> plant_part_, probe_plant_part_;
  std::vector<double> controller_w_, probe_controller_w_;
  int p_dofs_ = 0;
  void cache_plant_part(const std::vector<double>& w, std::vector<cplx>& g, std::vector<double>& wc) const;
  cplx nonlinear_L(int i, const Eigen::VectorXd& theta, bool probe) const;
  int rhp_ = 0;
};

/// Net turns of z = 1 + L around the origin along the polyline z_first, ..., z_last (the grid
/// values re + 1, im between indices first and last of one segment): the principal arguments of
/// the ends plus one turn per chord crossing the negative real axis (downwards +1, upwards -1).
/// Equal to the sum of the principal step angles arg(z_{i+1} / z_i) whenever no chord passes
/// within rounding of the origin; where one does (an ambiguous half-turn step), the segment
/// falls back to that sum.
double polyline_turns(const double* re, const double* im, int first, int last);

}  // namespace receptune
