"""analyze, loop_frequency_response, simulate and the problem view through Python."""
import math

import numpy as np
import pytest

import receptune
from conftest import assert_same_record, cli_json


@pytest.fixture(scope="module")
def mass_spring():
    return receptune.load_problem("mass_spring_1dof")


def test_problem_view(mass_spring):
    p = mass_spring
    assert p.name == "mass_spring_1dof" and p.n == 1
    assert p.delay == pytest.approx(0.1, abs=0.0)
    # The file's matrices: M = 1, C = 0.05 (lightly damped), K = 5, b = l = 1.
    assert p.M.shape == (1, 1) and p.K[0, 0] == 5.0 and p.b.tolist() == [1.0] and p.l.tolist() == [1.0]
    # receptance(w) is H(jw) b = 1 / (K - w^2 M + j w C): exact to rounding.
    for w in (0.0, 1.0, 3.7):
        h = 1.0 / (p.K[0, 0] - w * w * p.M[0, 0] + 1j * w * p.C[0, 0])
        assert p.receptance(w)[0] == pytest.approx(h, rel=1e-12)
    assert p.receptance([0.5, 1.0, 2.0]).shape == (3, 1)


@pytest.mark.parametrize("label_index", range(4))
def test_published_margins_of_mass_spring_1dof(mass_spring, label_index):
    """The papers' four designs (RE F1/F2, RD F1/F2): gain margins 14.3 / 10.2 / 44.7 / 8.0 dB,
    read from the problem file as published, and Ms close to 1.66."""
    d = [x for x in mass_spring.published if x["gain_margin_db"] is not None][label_index]
    r = receptune.analyze(mass_spring, d["controller"], d["gains"])
    assert r["stable"] and r["open_loop_rhp_poles"] == 0 and r["encirclements_ccw"] == 0
    # Published to 0.1 dB (one decimal): the first (smallest-frequency) margin within that rounding.
    assert r["gain_margins_db"][0] == pytest.approx(d["gain_margin_db"], abs=0.1)
    # "All four have achieved Ms close to 1.66": within 0.02, as tests/test_nyquist.cpp.
    assert r["ms"] == pytest.approx(1.66, abs=0.02)


def test_published_margin_values(mass_spring):
    got = [d["gain_margin_db"] for d in mass_spring.published if d["gain_margin_db"] is not None]
    assert got == [14.3, 10.2, 44.7, 8.0]


@pytest.mark.parametrize("args", [
    ("mass_spring_1dof", "RE", [-2.6097, -5.9599], {}),
    ("unstable_two_dof_tau05", "PID", [-4.4787, -3.3738, -11.1194], {}),
    ("two_dof_tau05", "PID", [1.7283, 1.0606, 1.9955], {"scenario": "load", "noise_filter": 8.0}),
])
def test_analyze_matches_cli_json(cli, args):
    problem, ctrl, gains, opts = args
    flags = []
    if "scenario" in opts:
        flags += ["--scenario", opts["scenario"]]
    if "noise_filter" in opts:
        flags += ["--noise-filter", repr(opts["noise_filter"])]
    c = cli_json(cli("analyze", problem, "--controller", ctrl, "--gains", ",".join(map(repr, gains)), "--json", *flags))
    py = receptune.analyze(problem, ctrl, np.array(gains), **opts)
    assert_same_record(c, py)


def test_loop_frequency_response_is_the_loop_gain(mass_spring):
    """RE: L(s) = -(f s + g) H(s) e^{-s tau} (docs/method.md section 2), evaluated by hand."""
    f, g = -2.6097, -5.9599
    w = np.array([0.1, 1.0, 2.2, 10.0])
    L = receptune.loop_frequency_response(mass_spring, "RE", [f, g], w)
    s = 1j * w
    H = 1.0 / (mass_spring.M[0, 0] * s**2 + mass_spring.C[0, 0] * s + mass_spring.K[0, 0])
    assert np.allclose(L, -(f * s + g) * H * np.exp(-s * mass_spring.delay), rtol=1e-12, atol=0)
    assert isinstance(receptune.loop_frequency_response(mass_spring, "RE", [f, g], 1.0), complex)


def test_pidf_is_listed_and_its_loop_is_the_filtered_pid(mass_spring):
    """PIDF: L(s) = (kp + ki/s + kd s/(1 + Tf s)) H(s) e^{-s tau} (docs/method.md section 2)."""
    listed = {c["name"]: c for c in receptune.controllers(mass_spring)}
    assert listed["PIDF"]["parameters"] == ["kp", "ki", "kd", "Tf"]
    kp, ki, kd, tf = 1.2, 0.8, 0.5, 0.25
    w = np.array([0.1, 1.0, 2.2, 10.0])
    L = receptune.loop_frequency_response(mass_spring, "PIDF", [kp, ki, kd, tf], w)
    s = 1j * w
    H = 1.0 / (mass_spring.M[0, 0] * s**2 + mass_spring.C[0, 0] * s + mass_spring.K[0, 0])
    q = kp + ki / s + kd * s / (1 + tf * s)
    assert np.allclose(L, q * H * np.exp(-s * mass_spring.delay), rtol=1e-12, atol=0)
    # PIDF:N=5 is PIDF with Tf = |kd/kp| / 5.
    Ln = receptune.loop_frequency_response(mass_spring, "PIDF:N=5", [kp, ki, kd], w)
    assert np.allclose(Ln, receptune.loop_frequency_response(mass_spring, "PIDF", [kp, ki, kd, kd / kp / 5], w),
                       rtol=1e-14, atol=0)


def test_simulate_matches_cli_json_and_series(cli, tmp_path):
    gains = [1.7283, 1.0606, 1.9955]
    csv = tmp_path / "step.csv"
    c = cli_json(cli("simulate", "two_dof_tau05", "--controller", "PID", "--gains", ",".join(map(repr, gains)),
                     "--csv", str(csv), "--json"))
    py = receptune.simulate("two_dof_tau05", "PID", gains)
    series = {k: py.pop(k) for k in ("t", "r", "y", "e", "u", "w", "x", "xdot")}
    assert_same_record(c, py, ignore=("csv",))
    rows = np.loadtxt(csv, delimiter=",", skiprows=1)
    assert rows.shape[0] == series["t"].size
    # The CSV has 12 significant digits: the arrays agree to that.
    for col, key in enumerate(("t", "r", "y", "e", "u", "w")):
        assert np.allclose(rows[:, col], series[key], rtol=1e-11, atol=1e-12)
    # IAE is the integral of |e| over the horizon: the trapezoid rule on the recorded series agrees
    # to the series' resolution (the simulator integrates its Hermite interpolant exactly).
    iae = np.trapz(np.abs(series["e"]), series["t"])
    assert iae == pytest.approx(py["iae"], rel=2e-3)


def test_simulate_record_every_thins_the_series():
    full = receptune.simulate("mass_spring_1dof", "RE", [-2.6097, -5.9599])
    thin = receptune.simulate("mass_spring_1dof", "RE", [-2.6097, -5.9599], record_every=10)
    assert thin["t"].size < full["t"].size / 5 and thin["iae"] == full["iae"]
    assert full["x"].shape == (full["t"].size, 1)


@pytest.mark.parametrize("anti_windup", [None, "clamping", "back-calculation:0.5"])
def test_saturation_keywords_match_the_cli(cli, tmp_path, anti_windup):
    """saturation / anti_windup as --saturation / --anti-windup, in analyze and simulate: the same
    JSON as the CLI, and a limit that binds (half the unsaturated peak) holds the controller output
    inside it (the plant input w = sat(u(t - tau)) in this disturbance-free scenario)."""
    gains = [1.7283, 1.0606, 1.9955]
    free = receptune.simulate("two_dof_tau05", "PID", gains)
    u = 0.5 * np.abs(free["w"]).max()
    flags = ["--saturation", f"{-u!r},{u!r}"] + (["--anti-windup", anti_windup] if anti_windup else [])
    kw = {"saturation": (-u, u), "anti_windup": anti_windup}
    g = ",".join(map(repr, gains))
    c = cli_json(cli("simulate", "two_dof_tau05", "--controller", "PID", "--gains", g, "--json", *flags,
                     "--csv", str(tmp_path / "s.csv")))  # the series recorded, as Python records it
    py = receptune.simulate("two_dof_tau05", "PID", gains, **kw)
    assert np.abs(py["w"]).max() == pytest.approx(u, rel=1e-12)  # the limit binds, and holds
    for k in ("t", "r", "y", "e", "u", "w", "x", "xdot"):
        py.pop(k)
    assert_same_record(c, py, ignore=("csv",))
    assert py["iae"] != free["iae"]
    c = cli_json(cli("analyze", "two_dof_tau05", "--controller", "PID", "--gains", g, "--json", *flags))
    assert_same_record(c, receptune.analyze("two_dof_tau05", "PID", gains, **kw))
    # The text form is the CLI's, too.
    assert receptune.simulate("two_dof_tau05", "PID", gains, saturation=f"{-u!r},{u!r}",
                              anti_windup=anti_windup)["iae"] == py["iae"]


def test_setpoint_weights_keywords_match_the_cli(cli, tmp_path):
    """setpoint_weights=(b, c) or "b,c" as --setpoint-weights b,c (MATLAB pid2, docs/method.md
    section 2): the same JSON as the CLI; the loop (verdict, Ms, margins) does not depend on b, c,
    the tracking response does; derivative_on="error" is the shorthand of (1, 1), and a
    contradicting pair is refused with the CLI's message."""
    gains = [0.571, 0.2829, 0.4713]
    g = ",".join(map(repr, gains))
    c = cli_json(cli("simulate", "two_dof_colocated_tau5", "--controller", "PID", "--gains", g, "--json",
                     "--setpoint-weights", "0.5,0.7", "--csv", str(tmp_path / "s.csv")))  # recorded, as Python records
    py = receptune.simulate("two_dof_colocated_tau5", "PID", gains, setpoint_weights=(0.5, 0.7))
    assert py["setpoint_weights"] == [0.5, 0.7] and py["derivative_on"] is None
    for k in ("t", "r", "y", "e", "u", "w", "x", "xdot"):
        py.pop(k)
    assert_same_record(c, py, ignore=("csv",))
    assert receptune.simulate("two_dof_colocated_tau5", "PID", gains, setpoint_weights="0.5,0.7")["iae"] == py["iae"]
    plain = receptune.simulate("two_dof_colocated_tau5", "PID", gains)
    assert plain["setpoint_weights"] == [1.0, 0.0] and plain["iae"] != py["iae"]
    on_error = receptune.simulate("two_dof_colocated_tau5", "PID", gains, derivative_on="error")
    assert on_error["iae"] == receptune.simulate("two_dof_colocated_tau5", "PID", gains,
                                                 setpoint_weights=(1, 1))["iae"]
    weighted = receptune.analyze("two_dof_colocated_tau5", "PID", gains, setpoint_weights=(0.5, 0.7))
    base = receptune.analyze("two_dof_colocated_tau5", "PID", gains)
    assert weighted["setpoint_weights"] == [0.5, 0.7] and base["setpoint_weights"] == [1.0, 0.0]
    assert weighted["iae"] != base["iae"]
    for k in ("stable", "ms", "gain_margins_db", "phase_margins_deg", "delay_margin"):
        assert weighted[k] == base[k], k
    assert_same_record(cli_json(cli("analyze", "two_dof_colocated_tau5", "--controller", "PID", "--gains", g,
                                    "--json", "--setpoint-weights", "0.5,0.7")), weighted)
    with pytest.raises(receptune.Error, match="give one of them"):
        receptune.simulate("two_dof_colocated_tau5", "PID", gains, derivative_on="error", setpoint_weights=(1, 0))
    with pytest.raises(receptune.Error, match="b,c"):
        receptune.simulate("two_dof_colocated_tau5", "PID", gains, setpoint_weights=(1, 2, 3))
