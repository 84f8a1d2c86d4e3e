#!/usr/bin/python3
"""What a user would write instead of receptune's assessment: a plain vectorised numpy F2
fitness (docs/method.md section 5) for a delayed single-input loop L(jw) = phi(jw)^T theta, or
for PIDF, L(jw) = q(jw) g(jw) with q(s) = kp + ki/s + kd s/(1 + Tf s) (not linear in Tf).

    /usr/bin/python3 benchmarks/numpy_fitness.py [PROBLEM [CONTROLLER [POINTS [CALLS]]]]

Reads the plant (M, C, K, b, l) and the delay from benchmarks/problems/PROBLEM.toml, builds the
regressor of RE (u = f x' + g x) or RD (u = f x'' + g x') on a POINTS-point log grid once (PIDF:
the plant part g = l H b e^{-s tau}), then times CALLS fitness evaluations at the problem's
published F2 gains of that structure (else its first; PIDF: the published PID's with Tf = 0.05 s,
as bench_assessment takes them):
    h    = (min_i |1 + L_i| - 1/Ms)^2
    m    = leftmost crossing of the real axis (Re L where Im L changes sign, interpolated)
    F2   = h + (m - (-1 + 1/Ms))^2 + 10 * sum of the crossings left of -1 + 1/Ms
and the same with the stability count a careful user adds (unwrapped angle of 1 + L).
Prints one line per variant: `numpy <variant> points=N us_per_eval=X fitness=F`.
Needs Debian's python3-numpy; says so and exits 2 when it is absent.
"""
import os
import sys
import time
import tomllib

try:
    import numpy as np
except ImportError:
    print("numpy absent: install python3-numpy (apt-get install -y python3-numpy) to time the numpy peer")
    sys.exit(2)

HERE = os.path.dirname(os.path.abspath(__file__))


def regressor(problem, controller, n):
    with open(os.path.join(HERE, "problems", problem + ".toml"), "rb") as f:
        p = tomllib.load(f)
    pl = p["plant"]
    M, C, K = (np.array(pl[k], dtype=float) for k in ("M", "C", "K"))
    b, l = np.array(pl["b"], dtype=float), np.array(pl["l"], dtype=float)
    tau, ms = float(p["delay"]), float(p.get("ms", 1.66))
    designs = [d for d in p.get("published", []) if d["controller"] == ("PID" if controller == "PIDF" else controller)]
    gains = next((d["gains"] for d in designs if d.get("label") == "F2"), designs[0]["gains"])
    if controller == "PIDF":
        gains = list(gains) + [0.05]
    modes = np.sqrt(np.abs(np.linalg.eigvals(np.linalg.solve(M, K))))
    # The range a user would pick (the reference peer: 1e-2 .. 1e3 rad/s for mass_spring_1dof).
    w = np.logspace(np.log10(modes.min() / 200), np.log10(max(10 * modes.max(), 100 / tau)), n)
    s = 1j * w
    # H(s) = (M s^2 + C s + K)^-1 b: displacement response to the input, one solve per point.
    A = M[None] * (s**2)[:, None, None] + C[None] * s[:, None, None] + K[None]
    H = np.linalg.solve(A, np.broadcast_to(b, (n, b.size))[..., None])[..., 0]
    delay = np.exp(-s * tau)
    x = H @ l  # measured displacement per unit input (l^T H)
    if controller == "RE":
        phi = np.stack([s * x, x], axis=1)
    elif controller == "RD":
        phi = np.stack([s**2 * x, s * x], axis=1)
    elif controller == "PIDF":
        return PidfLoop(s, x * delay), np.array(gains, dtype=float), ms
    else:
        raise SystemExit("numpy peer: RE, RD or PIDF only")
    # u = theta^T z and positive feedback into the plant input: L = -phi^T theta e^{-s tau}.
    return -(phi * delay[:, None]), np.array(gains, dtype=float), ms


class PidfLoop:
    """L = q(s) g on the grid (C = -q, u = q(s) e: L = q l H b e^{-s tau}); `phi @ theta` evaluates it."""

    def __init__(self, s, g):
        self.s, self.g = s, g

    def __matmul__(self, theta):
        kp, ki, kd, tf = theta
        return (kp + ki / self.s + kd * self.s / (1.0 + tf * self.s)) * self.g


def f2(theta, phi, ms):
    L = phi @ theta
    c = -1.0 + 1.0 / ms
    h = (np.min(np.abs(L + 1.0)) - 1.0 / ms) ** 2
    im, re = L.imag, L.real
    i = np.nonzero((im[:-1] < 0) != (im[1:] < 0))[0]
    if i.size == 0:
        return h + 1.0
    t = im[i] / (im[i] - im[i + 1])
    rc = re[i] + t * (re[i + 1] - re[i])
    return h + (rc.min() - c) ** 2 + 10.0 * np.maximum(0.0, c - rc).sum()


def f2_with_stability(theta, phi, ms):
    L = phi @ theta
    turns = np.sum(np.angle((1.0 + L[1:]) / (1.0 + L[:-1]))) / np.pi - np.angle(1.0 + L[-1]) / np.pi
    if abs(turns) > 0.5:
        return 1e6 * (1.0 + abs(turns))
    return f2(theta, phi, ms)


def main():
    problem = sys.argv[1] if len(sys.argv) > 1 else "mass_spring_1dof"
    controller = sys.argv[2] if len(sys.argv) > 2 else "RD"
    n = int(sys.argv[3]) if len(sys.argv) > 3 else 2000
    calls = int(sys.argv[4]) if len(sys.argv) > 4 else 2000
    phi, theta, ms = regressor(problem, controller, n)
    for name, fn in (("plain", f2), ("with_stability", f2_with_stability)):
        value = fn(theta, phi, ms)  # warm-up
        best = float("inf")
        for _ in range(5):  # best of 5 loops: the least disturbed by the other load of the machine
            t0 = time.process_time()
            for _ in range(calls):
                fn(theta, phi, ms)
            best = min(best, time.process_time() - t0)
        print(f"numpy {name} problem={problem} controller={controller} points={n} "
              f"us_per_eval={1e6 * best / calls:.2f} fitness={value:.6g}")


if __name__ == "__main__":
    main()
