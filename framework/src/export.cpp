// The controller in implementable forms (export.hpp).
#include <receptune/export.hpp>

#include <unsupported/Eigen/MatrixFunctions>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <sstream>

#include <receptune/error.hpp>
#include <receptune/margins.hpp>
#include <receptune/nyquist.hpp>

#include "complex_exp.hpp"

namespace receptune {

namespace {

using Poly = std::vector<double>;  // descending powers

Poly trim(Poly p) {
  std::size_t i = 0;
  while (i + 1 < p.size() && p[i] == 0.0) ++i;
  return Poly(p.begin() + static_cast<long>(i), p.end());
}
Poly mul(const Poly& a, const Poly& b) {
  Poly r(a.size() + b.size() - 1, 0.0);
  for (std::size_t i = 0; i < a.size(); ++i)
    for (std::size_t j = 0; j < b.size(); ++j) r[i + j] += a[i] * b[j];
  return r;
}
Poly add(const Poly& a, const Poly& b) {
  Poly r(std::max(a.size(), b.size()), 0.0);
  for (std::size_t i = 0; i < a.size(); ++i) r[r.size() - a.size() + i] += a[i];
  for (std::size_t i = 0; i < b.size(); ++i) r[r.size() - b.size() + i] += b[i];
  return r;
}
Poly scale(Poly a, double k) {
  for (double& x : a) x *= k;
  return a;
}
Poly power(const Poly& a, int k) {
  Poly r{1.0};
  for (int i = 0; i < k; ++i) r = mul(r, a);
  return r;
}
cplx polyval(const Poly& p, cplx s) {
  cplx v = 0.0;
  for (double c : p) v = v * s + c;
  return v;
}
int degree(const Poly& p) { return static_cast<int>(trim(p).size()) - 1; }

std::string num(double x) {
  if (x == 0.0) return "0";  // no "-0"
  char buf[40];
  std::snprintf(buf, sizeof buf, "%.10g", x);
  return buf;
}
std::string list(const Poly& p, const char* sep = ", ") {
  std::string s;
  for (std::size_t i = 0; i < p.size(); ++i) s += (i ? sep : "") + num(p[i]);
  return s;
}
std::string matrix_text(const Eigen::MatrixXd& m, bool python) {
  std::string s = python ? "[" : "[";
  for (Eigen::Index i = 0; i < m.rows(); ++i) {
    if (python) s += (i ? ", [" : "[");
    for (Eigen::Index j = 0; j < m.cols(); ++j) s += (j ? ", " : "") + num(m(i, j));
    s += python ? "]" : (i + 1 < m.rows() ? "; " : "");
  }
  s += "]";
  if (m.size() == 0) s = python ? "[[]]" : "[]";
  return s;
}

/// Faddeev-LeVerrier: characteristic polynomial of A (monic, descending) and the adjugate
/// coefficients M_k with adj(zI - A) = sum_k M_k z^(n-k).
void faddeev(const Eigen::MatrixXd& A, Poly& charpoly, std::vector<Eigen::MatrixXd>& Mk) {
  const Eigen::Index n = A.rows();
  charpoly.assign(static_cast<std::size_t>(n) + 1, 0.0);
  charpoly[0] = 1.0;
  Eigen::MatrixXd M = Eigen::MatrixXd::Zero(n, n);
  Mk.clear();
  for (Eigen::Index k = 1; k <= n; ++k) {
    M = A * M + charpoly[static_cast<std::size_t>(k - 1)] * Eigen::MatrixXd::Identity(n, n);
    Mk.push_back(M);
    charpoly[static_cast<std::size_t>(k)] = -(A * M).trace() / static_cast<double>(k);
  }
}

std::string difference_equation(const TransferFunction& d) {
  // den monic: u[k] = -a1 u[k-1] - ... + b0 e[k] + b1 e[k-1] + ...
  const std::size_t n = d.den.size() - 1;
  Poly b = d.num;
  while (b.size() < n + 1) b.insert(b.begin(), 0.0);
  std::ostringstream os;
  os << "u[k] =";
  bool first = true;
  auto term = [&](double c, const std::string& sig, std::size_t lag) {
    if (c == 0.0) return;
    os << (first ? (c < 0 ? " -" : " ") : (c < 0 ? " - " : " + ")) << num(std::fabs(c)) << " " << sig << "[k"
       << (lag ? "-" + std::to_string(lag) : "") << "]";
    first = false;
  };
  for (std::size_t i = 1; i <= n; ++i) term(-d.den[i], "u", i);
  for (std::size_t i = 0; i <= n; ++i) term(b[i], "e", i);
  if (first) os << " 0";
  return os.str();
}

const char* method_name(DiscretisationMethod m) {
  switch (m) {
    case DiscretisationMethod::Tustin: return "tustin";
    case DiscretisationMethod::Zoh: return "zoh";
    case DiscretisationMethod::Foh: return "foh";
  }
  return "tustin";
}

/// Exact Nyquist figures of the loop with its controller replaced by `implemented` (the same C(s)
/// times ratio(s)) and `extra_delay` added.
void sampled_figures(const Loop& loop, const Eigen::VectorXd& theta, const std::function<cplx(cplx)>& ratio,
                     bool still_neutral, double extra_delay, bool& stable, double& ms, double& dm) {
  LoopFunction f = make_loop_function(loop, theta);
  const auto L0 = f.L;
  const auto m0 = f.magnitude;
  f.L = [L0, ratio, extra_delay](cplx s) { return L0(s) * ratio(s) * detail::complex_exp(-s * extra_delay); };
  f.magnitude = [m0, L0, ratio](double w) {
    const cplx s(0.0, w);
    return (m0 ? m0(w) : std::abs(L0(s))) * std::abs(ratio(s));
  };
  f.delay += extra_delay;
  if (!still_neutral) {
    f.neutral = false;
    f.high_frequency_gain.reset();
  }
  NyquistOptions o;
  o.keep_curve = false;
  const NyquistReport r = analyze_nyquist(f, o);
  stable = r.stable;
  ms = r.ms;
  dm = delay_margin(r).margin;
}

}  // namespace

DiscretisationMethod discretisation_from_string(const std::string& s) {
  std::string t = s;
  std::transform(t.begin(), t.end(), t.begin(), [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  if (t == "tustin" || t == "bilinear") return DiscretisationMethod::Tustin;
  if (t == "zoh") return DiscretisationMethod::Zoh;
  if (t == "foh") return DiscretisationMethod::Foh;
  throw Error("unknown discretisation method '" + s + "' (known: tustin, zoh, foh)");
}
std::string to_string(DiscretisationMethod m) { return method_name(m); }

TransferFunction tustin(const TransferFunction& c, double ts) {
  if (!(ts > 0) || !std::isfinite(ts)) throw Error("the sampling period must be > 0");
  const Poly n = trim(c.num), d = trim(c.den);
  const int N = degree(d);
  if (degree(n) > N) throw Error("Tustin discretisation of an improper transfer function");
  auto map = [&](const Poly& p) {
    Poly r(static_cast<std::size_t>(N) + 1, 0.0);
    const int m = degree(p);
    for (int k = 0; k <= m; ++k) {
      const double ck = p[static_cast<std::size_t>(m - k)];  // coefficient of s^k
      if (ck == 0.0) continue;
      r = add(r, scale(mul(power({1.0, -1.0}, k), power({1.0, 1.0}, N - k)), ck * std::pow(2.0 / ts, k)));
    }
    return r;
  };
  TransferFunction z{map(n), map(d)};
  const double lead = z.den[0];
  z.num = scale(z.num, 1.0 / lead);
  z.den = scale(z.den, 1.0 / lead);
  return z;
}

StateSpaceForm hold_discretisation(const StateSpaceForm& c, double ts, DiscretisationMethod method) {
  if (!(ts > 0) || !std::isfinite(ts)) throw Error("the sampling period must be > 0");
  const Eigen::Index n = c.A.rows(), m = c.B.cols();
  if (n == 0) return c;
  StateSpaceForm d = c;
  if (method == DiscretisationMethod::Zoh) {
    Eigen::MatrixXd E = Eigen::MatrixXd::Zero(n + m, n + m);
    E.topLeftCorner(n, n) = c.A * ts;
    E.topRightCorner(n, m) = c.B * ts;
    const Eigen::MatrixXd X = E.exp();
    d.A = X.topLeftCorner(n, n);
    d.B = X.topRightCorner(n, m);
    return d;
  }
  if (method == DiscretisationMethod::Foh) {
    // Triangle hold (u linear between samples): x_{k+1} = Phi x_k + M0 u_k + M1 (u_{k+1} - u_k);
    // with xi = x - M1 u:  Ad = Phi, Bd = M0 + (Phi - I) M1, Cd = C, Dd = D + C M1.
    Eigen::MatrixXd E = Eigen::MatrixXd::Zero(n + 2 * m, n + 2 * m);
    E.block(0, 0, n, n) = c.A * ts;
    E.block(0, n, n, m) = c.B * ts;
    E.block(n, n + m, m, m) = Eigen::MatrixXd::Identity(m, m);
    const Eigen::MatrixXd X = E.exp();
    const Eigen::MatrixXd Phi = X.block(0, 0, n, n), M0 = X.block(0, n, n, m), M1 = X.block(0, n + m, n, m);
    d.A = Phi;
    d.B = M0 + (Phi - Eigen::MatrixXd::Identity(n, n)) * M1;
    d.D = c.D + c.C * M1;
    return d;
  }
  // Tustin on the state space (bilinear): Ad = (I - A T/2)^-1 (I + A T/2), Bd = (I - A T/2)^-1 B T,
  // Cd = C (I - A T/2)^-1, Dd = D + C (I - A T/2)^-1 B T/2 (the same transfer function as tustin()).
  const Eigen::MatrixXd I = Eigen::MatrixXd::Identity(n, n);
  const Eigen::MatrixXd Minv = (I - c.A * (ts / 2)).inverse();
  d.A = Minv * (I + c.A * (ts / 2));
  d.B = Minv * c.B * ts;
  d.C = c.C * Minv;
  d.D = c.D + c.C * Minv * c.B * (ts / 2);
  return d;
}

TransferFunction ss_to_tf(const StateSpaceForm& ss) {
  const Eigen::Index n = ss.A.rows();
  if (ss.B.cols() != 1 || ss.C.rows() != 1 || ss.D.rows() != 1 || ss.D.cols() != 1)
    throw Error("ss_to_tf: a SISO state-space form is needed");
  Poly den;
  std::vector<Eigen::MatrixXd> Mk;
  faddeev(ss.A, den, Mk);
  const double D = ss.D(0, 0);
  Poly nm(static_cast<std::size_t>(n) + 1, 0.0);
  nm[0] = D;
  for (Eigen::Index k = 1; k <= n; ++k)
    nm[static_cast<std::size_t>(k)] = (ss.C * Mk[static_cast<std::size_t>(k - 1)] * ss.B)(0, 0) + D * den[static_cast<std::size_t>(k)];
  return {nm, den};
}

StateSpaceForm tf_to_ss(const TransferFunction& tf) {
  const Poly d = trim(tf.den);
  Poly b = trim(tf.num);
  const int n = degree(d);
  if (degree(b) > n) throw Error("no state-space form of an improper transfer function");
  while (static_cast<int>(b.size()) < n + 1) b.insert(b.begin(), 0.0);
  const double a0 = d[0];
  StateSpaceForm ss;
  ss.A = Eigen::MatrixXd::Zero(n, n);
  ss.B = Eigen::MatrixXd::Zero(n, 1);
  ss.C = Eigen::MatrixXd::Zero(1, n);
  ss.D = Eigen::MatrixXd::Constant(1, 1, b[0] / a0);
  if (n > 0) ss.B(0, 0) = 1.0;
  for (int j = 0; j < n; ++j) {
    ss.A(0, j) = -d[static_cast<std::size_t>(j) + 1] / a0 + 0.0;  // + 0.0: no "-0" in the printed matrix
    if (j + 1 < n) ss.A(j + 1, j) = 1.0;
    ss.C(0, j) = b[static_cast<std::size_t>(j) + 1] / a0 - d[static_cast<std::size_t>(j) + 1] / a0 * b[0] / a0;
  }
  return ss;
}

namespace {

// Roots of a polynomial (descending powers) from its companion matrix.
std::vector<cplx> poly_roots(const Poly& p0) {
  const Poly p = trim(p0);
  const int dg = degree(p);
  std::vector<cplx> r;
  if (dg <= 0) return r;
  Eigen::MatrixXd comp = Eigen::MatrixXd::Zero(dg, dg);
  for (int j = 0; j < dg; ++j) comp(0, j) = -p[static_cast<std::size_t>(j) + 1] / p[0];
  for (int j = 1; j < dg; ++j) comp(j, j - 1) = 1.0;
  const Eigen::VectorXcd z = comp.eigenvalues();
  for (Eigen::Index i = 0; i < z.size(); ++i) r.push_back(z[i]);
  return r;
}

// q(s) of a PID-family law with kd s -> kd s/(1 + Tf s) and ka s^2 -> ka s^2/(1 + Tf s)^2
// (fpow = 2 with an acceleration term, 1 with a derivative, 0 without either).
TransferFunction filtered_pid(const PidForm& k, double Tf, int fpow) {
  const Poly sfac = k.ki != 0.0 ? Poly{1.0, 0.0} : Poly{1.0};
  const Poly F{Tf, 1.0};
  const Poly den = mul(sfac, power(F, fpow));
  Poly nm = scale(den, k.kp);
  if (k.ki != 0.0) nm = add(nm, scale(power(F, fpow), k.ki));
  if (k.kd != 0.0) nm = add(nm, scale(mul(mul({1.0, 0.0}, sfac), power(F, fpow - 1)), k.kd));
  if (k.ka != 0.0) nm = add(nm, scale(mul(mul({1.0, 0.0, 0.0}, sfac), power(F, fpow - 2)), k.ka));
  return {trim(nm), den};
}

// The designed q(s) (x.ideal, its zeros, poles and gain) and the implemented one (x.filtered and
// its state space): the structure's own derivative filter when it has one (PIDF), otherwise the
// filter Tf of the options or 1/(N wc).
void pid_forms(ControllerExport& x, const PidForm& k, const ExportOptions& o) {
  const bool integ = k.ki != 0.0;
  const bool own_filter = k.tf > 0.0 && k.kd != 0.0 && k.ka == 0.0;
  if (own_filter) {
    x.ideal = filtered_pid(k, k.tf, 1);
  } else {
    x.ideal.den = integ ? Poly{1.0, 0.0} : Poly{1.0};
    x.ideal.num = trim(integ ? Poly{k.ka, k.kd, k.kp, k.ki} : Poly{k.ka, k.kd, k.kp});
  }
  const std::string q = std::string("kp + ki/s + kd s") + (own_filter ? "/(1 + Tf s)" : "") + (k.ka != 0.0 ? " + ka s^2" : "");
  x.law = "u = q(s) e on the error e = r - y (y = l x), q(s) = " + q +
          "; the plant force is b u(t - tau). Negative feedback: the closed loop is feedback(C*P, 1) with P = l H(s) b e^{-s tau}."
          " receptune's default simulation puts the derivative" + std::string(k.ka != 0.0 ? " and acceleration" : "") +
          " on the measurement -y (same loop, no kick on a setpoint step).";
  x.zeros = poly_roots(x.ideal.num);
  x.poles = poly_roots(x.ideal.den);
  x.zpk_gain = trim(x.ideal.num).front() / x.ideal.den.front();
  if (own_filter) {
    x.filter_time_constant = k.tf;
    x.filtered = x.ideal;
  } else {
    const int fpow = k.ka != 0.0 ? 2 : (k.kd != 0.0 ? 1 : 0);
    double Tf = 0.0;
    if (fpow > 0) {
      if (o.filter_time_constant) {
        Tf = *o.filter_time_constant;
      } else {
        if (!(x.crossover > 0)) throw Error("export: the loop has no gain crossover to place the derivative filter; give --tf");
        Tf = 1.0 / (o.noise_filter * x.crossover);
      }
    }
    x.filter_time_constant = Tf;
    x.filtered = filtered_pid(k, Tf, fpow);
  }
  x.ss = tf_to_ss(x.filtered);
  x.state_order = "controllable canonical form of q_f(s) (MATLAB tf2ss convention), input e, output u";
  // The reference path C_r: q with kp -> b kp, kd -> c kd, ka -> c ka (the integral keeps r - y).
  const double b = o.setpoint.b, c = o.setpoint.c;
  x.setpoint = o.setpoint;
  const PidForm kr{b * k.kp, k.ki, c * k.kd, c * k.ka, k.tf};
  const int fpow = own_filter ? 1 : (k.ka != 0.0 ? 2 : (k.kd != 0.0 ? 1 : 0));
  if (own_filter) {
    x.reference_ideal = filtered_pid(kr, k.tf, 1);
  } else {
    x.reference_ideal.den = x.ideal.den;
    x.reference_ideal.num = trim(integ ? Poly{kr.ka, kr.kd, kr.kp, kr.ki} : Poly{kr.ka, kr.kd, kr.kp});
  }
  x.reference_filtered = filtered_pid(kr, x.filter_time_constant, fpow);
  x.reference_filtered.den = x.filtered.den;  // the same filter; trim may not shorten a denominator
}

}  // namespace

ControllerExport export_controller(const Loop& loop, const Eigen::VectorXd& theta, const ExportOptions& o) {
  loop.check_gains(theta);
  if (o.ts < 0 || !std::isfinite(o.ts)) throw Error("--ts must be a finite sampling period > 0");
  if (o.filter_time_constant && !(*o.filter_time_constant > 0 && std::isfinite(*o.filter_time_constant)))
    throw Error("--tf must be a finite derivative filter time constant > 0");
  const std::string name = loop.controller().name();
  const std::optional<PidForm> form = loop.controller().pid_form(theta);
  const bool re = name == "RE", rd = name == "RD";
  if (!(form || re || rd))
    throw Error("export knows the laws of RE, RD and the PID family (PID, PIDA, PIDF); '" + name +
                "' is a plugin whose law is its own");
  ControllerExport x;
  x.structure = name;
  x.parameter_names = loop.parameter_names();
  x.gains = theta;
  x.output_feedback = form.has_value();
  x.ts = o.ts;
  x.method = o.method;

  NyquistOptions no;
  const NyquistReport design = analyze_nyquist(loop, theta, no);
  for (double w : design.phase_margin_frequencies) x.crossover = std::max(x.crossover, w);
  x.ms_design = design.ms;
  x.delay_margin_design = delay_margin(design).margin;
  const int n = loop.plant().dofs();
  std::function<cplx(cplx)> ratio = [](cplx) { return cplx(1.0); };
  bool neutral = loop.controller().neutral();

  if (x.output_feedback) {
    pid_forms(x, *form, o);
    const TransferFunction qf = x.filtered;
    const Loop* lp = &loop;
    const Eigen::VectorXd th = theta;
    ratio = [qf, lp, th](cplx s) {
      const cplx q = -lp->controller_transfer(s, th)(0);
      const cplx f = polyval(qf.num, s) / polyval(qf.den, s);
      return q == cplx(0.0) ? cplx(1.0) : f / q;
    };
    neutral = false;  // the filtered acceleration term is proper
  } else {
    const Eigen::VectorXd f = theta.head(n), g = theta.tail(n);
    x.ss.A.resize(0, 0);
    x.ss.B.resize(0, 2 * n);
    x.ss.C.resize(1, 0);
    x.ss.D.resize(1, 2 * n);
    x.ss.D << g.transpose(), f.transpose();
    const std::string lo = re ? "x" : "x'", hi = re ? "x'" : "x''";
    x.law = std::string("u(t) = f^T ") + hi + "(t) + g^T " + lo + "(t) (positive convention: the closed loop is M s^2 + C s + K - b " +
            (re ? "(s f + g)^T" : "(s^2 f + s g)^T") +
            " e^{-s tau}); the plant force is b u(t - tau). A static gain row K = [g^T f^T] on the measured vector [" + lo + "; " +
            hi + "]; in MATLAB's u = -K x convention (place, lqr) the gain is -K.";
    const auto range = [n](const std::string& v) { return n == 1 ? v + "1" : v + "1.." + v + std::to_string(n); };
    x.state_order = "inputs [" + range(lo) + ", " + range(hi) +
                    "] (the plant's degrees of freedom in the order of the rows of M), no controller state";
  }

  // ---- discrete form ----
  if (o.ts > 0) {
    if (x.output_feedback) {
      if (o.method == DiscretisationMethod::Tustin) {
        x.discrete = tustin(x.filtered, o.ts);
        x.discrete_ss = hold_discretisation(x.ss, o.ts, o.method);
        if (x.filter_time_constant > 0 && x.filter_time_constant < o.ts / 2)
          x.warnings.push_back("Tf = " + num(x.filter_time_constant) + " s < Ts/2: Tustin puts the filter pole at z = " +
                               num((o.ts - 2 * x.filter_time_constant) / (o.ts + 2 * x.filter_time_constant)) +
                               " < 0 (alternating ringing); use a smaller Ts, a larger --tf or zoh");
      } else {
        x.discrete_ss = hold_discretisation(x.ss, o.ts, o.method);
        x.discrete = ss_to_tf(x.discrete_ss);
      }
      x.difference_equation = difference_equation(x.discrete);
    } else {
      x.discrete_ss = x.ss;
      x.difference_equation = std::string("u[k] = f^T ") + (re ? "x'" : "x''") + "[k] + g^T " + (re ? "x" : "x'") +
                              "[k] (the same gains on the samples, held over each period)";
    }
    if (x.crossover > 0 && o.ts > 0.1 / x.crossover)
      x.warnings.push_back("Ts = " + num(o.ts) + " s > 0.1/wc = " + num(0.1 / x.crossover) + " s (wc = " + num(x.crossover) +
                           " rad/s): the sample-and-hold delay Ts/2 eats a noticeable part of the phase margin");
  }
  // ---- the implemented loop, continuous and sampled ----
  bool stable_c = false;
  sampled_figures(loop, theta, ratio, neutral, 0.0, stable_c, x.ms_continuous, x.delay_margin_continuous);
  if (!stable_c) x.warnings.push_back("the loop with the implemented (filtered) controller is NOT stable");
  if (o.ts > 0) {
    sampled_figures(loop, theta, ratio, neutral, o.ts / 2, x.stable_sampled, x.ms_sampled, x.delay_margin_sampled);
    if (!x.stable_sampled) x.warnings.push_back("the sampled loop (extra delay Ts/2) is NOT stable");
  }

  // ---- ready-to-paste lines ----
  const std::string ts = num(o.ts);
  if (x.output_feedback) {
    x.matlab.push_back("C = tf([" + list(x.ideal.num) + "], [" + list(x.ideal.den) + "]);  % q(s) as designed, u = C e");
    if (form->ka == 0.0 && form->kd != 0.0 && x.filter_time_constant > 0)
      x.matlab.push_back("Cf = pid(" + num(theta[0]) + ", " + num(theta[1]) + ", " + num(theta[2]) + ", " +
                         num(x.filter_time_constant) + ");  % kp + ki/s + kd s/(Tf s + 1)");
    else
      x.matlab.push_back("Cf = tf([" + list(x.filtered.num) + "], [" + list(x.filtered.den) + "]);  % with the derivative filter");
    x.matlab.push_back("Css = ss(" + matrix_text(x.ss.A, false) + ", " + matrix_text(x.ss.B, false) + ", " +
                       matrix_text(x.ss.C, false) + ", " + matrix_text(x.ss.D, false) + ");");
    x.python.push_back("import control");
    x.python.push_back("C = control.tf([" + list(x.ideal.num) + "], [" + list(x.ideal.den) + "])  # q(s) as designed, u = C e");
    x.python.push_back("Cf = control.tf([" + list(x.filtered.num) + "], [" + list(x.filtered.den) + "])  # with the derivative filter");
    if (!(x.setpoint == SetpointWeights{})) {
      // u = Cr r - Cf y: the reference path of the 2-DOF law (setpoint weights b, c).
      if (form->ka == 0.0 && x.filter_time_constant > 0)
        x.matlab.push_back("C2 = pid2(" + num(form->kp) + ", " + num(form->ki) + ", " + num(form->kd) + ", " +
                           num(x.filter_time_constant) + ", " + num(x.setpoint.b) + ", " + num(x.setpoint.c) +
                           ");  % u = kp (b r - y) + ki/s (r - y) + kd s/(Tf s + 1) (c r - y)");
      x.matlab.push_back("Cr = tf([" + list(x.reference_filtered.num) + "], [" + list(x.reference_filtered.den) +
                         "]);  % u = Cr r - Cf y");
      x.python.push_back("Cr = control.tf([" + list(x.reference_filtered.num) + "], [" + list(x.reference_filtered.den) +
                         "])  # u = Cr r - Cf y");
    }
    x.python.push_back("Css = control.ss(" + matrix_text(x.ss.A, true) + ", " + matrix_text(x.ss.B, true) + ", " +
                       matrix_text(x.ss.C, true) + ", " + matrix_text(x.ss.D, true) + ")");
    if (o.ts > 0) {
      x.matlab.push_back("Cd = tf([" + list(x.discrete.num) + "], [" + list(x.discrete.den) + "], " + ts + ");  % = c2d(Cf, " + ts +
                         ", '" + method_name(o.method) + "')");
      x.python.push_back("Cd = control.tf([" + list(x.discrete.num) + "], [" + list(x.discrete.den) + "], " + ts +
                         ")  # = control.sample_system(Cf, " + ts + ", method='" + method_name(o.method) + "')");
    }
  } else {
    x.matlab.push_back("K = " + matrix_text(x.ss.D, false) + ";  % u = K [" + std::string(re ? "x; x'" : "x'; x''") +
                       "]; MATLAB's u = -K x convention: use -K");
    x.python.push_back("import numpy as np");
    x.python.push_back("K = np.array(" + matrix_text(x.ss.D, true) + ")  # u = K @ np.concatenate([" +
                       std::string(re ? "x, xdot" : "xdot, xddot") + "])");
  }
  return x;
}

}  // namespace receptune
