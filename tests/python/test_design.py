"""design through Python: the CLI's result.json, the same search for the same seed, the GIL."""
import json
import threading
import time

import numpy as np
import pytest

import receptune
from conftest import assert_same_record, cli_json


@pytest.mark.parametrize("case", [
    ("mass_spring_1dof", "RE", "de", None, None, "400", "3", {}),
    ("two_dof_tau05", "PID", "pso", "F5", "iae", "300", "7", {"mt": 2.0}),
    ("two_dof_tau05", "PID", "ga", "F3", None, "300", "2", {"option": "population=30"}),
])
def test_design_matches_cli_result_json(cli, tmp_path, case):
    problem, ctrl, opt, form, obj, budget, seed, extra = case
    flags = ["--optimizer", opt, "--budget", budget, "--seed", seed]
    kwargs = {}
    if form:
        flags += ["--formulation", form]
    if obj:
        flags += ["--objective", obj]
    if "mt" in extra:
        flags += ["--mt", repr(extra["mt"])]
        kwargs["mt"] = extra["mt"]
    optimizer_options = {}
    if "option" in extra:
        flags += ["--option", extra["option"]]
        k, v = extra["option"].split("=")
        optimizer_options[k] = int(v)
    out = tmp_path / "d"
    c = cli_json(cli("design", problem, "--controller", ctrl, *flags, "--json", "--no-plots", "--out", str(out)))
    assert json.loads((out / "result.json").read_text()) == c
    py = receptune.design(problem, ctrl, opt, form, obj, seed=int(seed), budget=int(budget),
                          optimizer_options=optimizer_options, **kwargs)
    assert isinstance(py["gains"], np.ndarray) and py["gains"].shape == (len(c["gains"]),)
    assert_same_record(c, py)


def test_design_is_verified_by_the_exact_analysis():
    d = receptune.design("mass_spring_1dof", "RE", "de", budget=400, seed=3)
    a = receptune.analyze("mass_spring_1dof", "RE", d["gains"])
    assert d["success"] and a["stable"]
    assert d["ms"] == a["ms"] and d["ms"] <= d["ms_target"] * (1 + 1e-9)


def test_gil_is_released_during_design():
    """A second Python thread keeps running while design() computes: the longest pause between
    its iterations is a small fraction of the call (with the GIL held it would be all of it)."""
    done = threading.Event()
    span = {}

    def work():
        t0 = time.perf_counter()
        # The budget alone as the stop (the design's own rules end it in ~0.15 s, too short to tell).
        receptune.design("two_dof_tau05", "PID", "de", "F5", "iae", budget=20000, seed=1, stop_rules="off")
        span["call"] = time.perf_counter() - t0
        done.set()

    th = threading.Thread(target=work)
    stamps = []
    th.start()
    while not done.is_set():
        stamps.append(time.perf_counter())
        time.sleep(0.001)
    th.join()
    gaps = np.diff(stamps)
    assert span["call"] > 0.2, "the design must be long enough to tell"
    assert gaps.max() < 0.5 * span["call"], (gaps.max(), span["call"])
