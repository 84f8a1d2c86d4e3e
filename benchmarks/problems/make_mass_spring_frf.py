#!/usr/bin/env python3
"""Writes mass_spring_1dof_frf.csv: the exact receptance H(jw) = 1/(-w^2 + 0.01 jw + 5) of the
mass_spring_1dof problem (problems.md) as if it had been measured, for the measured-plant example
and its interpolation test.

Grid: 3000 points log-spaced on [0.01, 100] rad/s, plus 1000 points w = wd + sigma tan(theta),
theta uniform, |w - wd| <= 1, which step the phase of the lightly damped mode (sigma = 0.005,
zeta ~ 0.0022) uniformly through the resonance, so the peak is resolved. Each w is rounded to 10
significant digits first and H is evaluated at the rounded w, so the file is exact to the 13
digits printed. Run: python3 make_mass_spring_frf.py > mass_spring_1dof_frf.csv
"""
import math

M, C, K = 1.0, 0.01, 5.0
sigma = C / (2 * M)
wd = math.sqrt(K / M - sigma ** 2)

ws = {float("%.10g" % (0.01 * 10 ** (4 * i / 2999))) for i in range(3000)}
theta_max = math.atan(1.0 / sigma)
for i in range(1000):
    theta = -theta_max + 2 * theta_max * i / 999
    ws.add(float("%.10g" % (wd + sigma * math.tan(theta))))

print("# mass_spring_1dof: H(jw) = 1/(-w^2 + 0.01 jw + 5), exact (see make_mass_spring_frf.py)")
print("w,re,im")
for w in sorted(ws):
    h = 1.0 / complex(K - M * w * w, C * w)
    print("%.10g,%.13g,%.13g" % (w, h.real, h.imag))
