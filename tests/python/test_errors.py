"""Bad arguments: receptune.Error (a ValueError) with the CLI's one-line message, never a crash."""
import math

import numpy as np
import pytest

import receptune
from conftest import cli_error_message

RE_GAINS = "-2.6097,-5.9599"


def test_error_is_a_value_error():
    assert issubclass(receptune.Error, ValueError)


@pytest.mark.parametrize("cli_args,call", [
    (["analyze", "mass_spring_1dof", "--controller", "RE", "--gains", "1"],
     lambda: receptune.analyze("mass_spring_1dof", "RE", [1.0])),
    (["analyze", "mass_spring_1dof", "--controller", "NOPE", "--gains", RE_GAINS],
     lambda: receptune.analyze("mass_spring_1dof", "NOPE", [-2.6097, -5.9599])),
    (["analyze", "no_such_problem", "--controller", "RE", "--gains", RE_GAINS],
     lambda: receptune.load_problem("no_such_problem")),
    (["analyze", "mass_spring_1dof", "--controller", "RE", "--gains", RE_GAINS, "--ms", "0.5"],
     lambda: receptune.analyze("mass_spring_1dof", "RE", [-2.6097, -5.9599], ms=0.5)),
    (["analyze", "mass_spring_1dof", "--controller", "RE", "--gains", RE_GAINS, "--horizon", "-1"],
     lambda: receptune.analyze("mass_spring_1dof", "RE", [-2.6097, -5.9599], horizon=-1.0)),
    (["analyze", "two_dof_tau05", "--controller", "PID", "--gains", "1,1,1", "--derivative-on", "x"],
     lambda: receptune.analyze("two_dof_tau05", "PID", [1, 1, 1], derivative_on="x")),
    (["simulate", "mass_spring_1dof", "--controller", "RE", "--gains", RE_GAINS, "--scenario", "tracking"],
     lambda: receptune.simulate("mass_spring_1dof", "RE", [-2.6097, -5.9599], scenario="tracking")),
    (["simulate", "two_dof_tau05", "--controller", "PID", "--gains", "1,1,1", "--steps-per-delay", "0"],
     lambda: receptune.simulate("two_dof_tau05", "PID", [1, 1, 1], steps_per_delay=0)),
    (["design", "mass_spring_1dof", "--controller", "RE", "--optimizer", "nope", "--no-plots", "--out", "/tmp/x"],
     lambda: receptune.design("mass_spring_1dof", "RE", "nope")),
    (["design", "mass_spring_1dof", "--controller", "RE", "--optimizer", "de", "--formulation", "F1",
      "--objective", "iae", "--no-plots", "--out", "/tmp/x"],
     lambda: receptune.design("mass_spring_1dof", "RE", "de", "F1", "iae")),
    (["design", "mass_spring_1dof", "--controller", "RE", "--optimizer", "de", "--budget", "0", "--no-plots",
      "--out", "/tmp/x"],
     lambda: receptune.design("mass_spring_1dof", "RE", "de", budget=0)),
    (["design", "mass_spring_1dof", "--controller", "RE", "--optimizer", "de", "--option", "F=abc", "--no-plots",
      "--out", "/tmp/x"],
     lambda: receptune.design("mass_spring_1dof", "RE", "de", optimizer_options={"F": "abc"})),
    (["analyze", "two_dof_tau05", "--controller", "PID", "--gains", "1,1,1", "--saturation", "-1"],
     lambda: receptune.analyze("two_dof_tau05", "PID", [1, 1, 1], saturation=-1)),
    (["simulate", "two_dof_tau05", "--controller", "PID", "--gains", "1,1,1", "--saturation", "2,1"],
     lambda: receptune.simulate("two_dof_tau05", "PID", [1, 1, 1], saturation=(2, 1))),
    (["simulate", "two_dof_tau05", "--controller", "PID", "--gains", "1,1,1", "--anti-windup", "clamping"],
     lambda: receptune.simulate("two_dof_tau05", "PID", [1, 1, 1], anti_windup="clamping")),
    (["analyze", "two_dof_tau05", "--controller", "PID", "--gains", "1,1,1", "--saturation", "1",
      "--anti-windup", "sometimes"],
     lambda: receptune.analyze("two_dof_tau05", "PID", [1, 1, 1], saturation=1, anti_windup="sometimes")),
    (["design", "two_dof_tau05", "--controller", "PID", "--optimizer", "de", "--formulation", "F5",
      "--saturation", "abc", "--no-plots", "--out", "/tmp/x"],
     lambda: receptune.design("two_dof_tau05", "PID", "de", "F5", saturation="abc")),
    (["analyze", "mass_spring_1dof", "--controller", "RE", "--gains", "nan,1"],
     lambda: receptune.analyze("mass_spring_1dof", "RE", [math.nan, 1.0])),
    (["simulate", "mass_spring_1dof", "--controller", "RE", "--gains", "1,-inf"],
     lambda: receptune.simulate("mass_spring_1dof", "RE", np.array([1.0, -math.inf]))),
    (["analyze", "mass_spring_1dof", "--controller", "RE", "--gains", "1,2,3"],
     lambda: receptune.analyze("mass_spring_1dof", "RE", np.zeros(3))),
    (["design", "mass_spring_1dof", "--controller", "RE", "--optimizer", "de", "--initial", "inf,1", "--no-plots",
      "--out", "/tmp/x"],
     lambda: receptune.design("mass_spring_1dof", "RE", "de", initial=[math.inf, 1.0])),
])
def test_same_message_as_the_cli(cli, cli_args, call):
    proc = cli(*cli_args, expect_ok=False)
    assert proc.returncode == 2
    with pytest.raises(receptune.Error) as e:
        call()
    assert str(e.value) == cli_error_message(proc)
    assert "\n" not in str(e.value)


@pytest.mark.parametrize("gains", [
    [float("nan"), 1.0], [float("inf"), 1.0], np.array([1.0, math.nan]), "ab", None, 3.0,
    [[1.0, 2.0]], np.zeros((2, 1)), [1.0, "x"], [1.0, None], [True, 1.0], [], np.zeros(3),
])
def test_bad_gains_raise_error(gains):
    with pytest.raises(receptune.Error):
        receptune.analyze("mass_spring_1dof", "RE", gains)
    with pytest.raises(receptune.Error):
        receptune.simulate("mass_spring_1dof", "RE", gains)
    with pytest.raises(receptune.Error):
        receptune.loop_frequency_response("mass_spring_1dof", "RE", gains, [1.0])


@pytest.mark.parametrize("call", [
    lambda: receptune.loop_frequency_response("mass_spring_1dof", "RE", [-2.6, -5.9], [1.0, math.nan]),
    lambda: receptune.load_problem("mass_spring_1dof").receptance(math.inf),
    lambda: receptune.load_problem(42),
    lambda: receptune.analyze("mass_spring_1dof", "RE", [-2.6, -5.9], horizon="long"),
    lambda: receptune.analyze("mass_spring_1dof", "RE", [-2.6, -5.9], ms=math.nan),
    lambda: receptune.simulate("mass_spring_1dof", "RE", [-2.6, -5.9], record_every=2.5),
    lambda: receptune.simulate("two_dof_tau05", "PID", [1, 1, 1], output_row=[1.0]),
    lambda: receptune.design("mass_spring_1dof", "RE", "de", budget=100, nonsense=1),
    lambda: receptune.design("mass_spring_1dof", "RE", "de", budget=100, horizon=math.inf),
    lambda: receptune.design("mass_spring_1dof", "RE", "de", budget=100, initial=[1.0]),
    lambda: receptune.design("mass_spring_1dof", "RE", "de", budget=100, initial=[math.nan, 1.0]),
    lambda: receptune.design("mass_spring_1dof", "RE", "de", budget=100, seed=-1),
    lambda: receptune.design("mass_spring_1dof", "RE", "de", budget=[1]),
])
def test_bad_arguments_raise_error(call):
    with pytest.raises(receptune.Error):
        call()
