"""receptune: robust controllers for vibrating structures with a time delay, from Python.

The C++ library does the work (the exact Nyquist analysis, the delayed simulation, the design
with an optimizer plugin); this package calls it in-process. The dicts returned by
:func:`analyze`, :func:`simulate` and :func:`design` are built by the same library code as the
CLI's ``--json`` output and ``result.json``, so they have the same keys and values.

Every failure the CLI would report as ``receptune: error: MESSAGE`` raises :class:`Error`
(a :class:`ValueError`) with that MESSAGE.  See docs/python.md for a worked session.
"""

from ._receptune import (  # noqa: F401  (re-exported API)
    BatchEvaluation,
    BudgetExhausted,
    Error,
    Evaluation,
    ProblemView,
    Problem,
    __version__,
    controllers,
    load_plugin,
    load_problem,
    loaded_plugins,
    loop_frequency_response,
    optimizers,
    problems,
    unregister_optimizer,
)
from . import _receptune as _core

__all__ = [
    "BatchEvaluation",
    "BudgetExhausted",
    "Error",
    "Evaluation",
    "ProblemView",
    "register_optimizer",
    "unregister_optimizer",
    "bench",
    "bench_records",
    "Problem",
    "analyze",
    "controllers",
    "design",
    "load_plugin",
    "load_problem",
    "loaded_plugins",
    "loop_frequency_response",
    "optimizers",
    "problems",
    "simulate",
]


def analyze(problem, controller, gains, *, ms=None, derivative_on=None, setpoint_weights=None, horizon=None,
            scenario=None, noise_filter=None, saturation=None, anti_windup=None):
    """The exact verified analysis of one gain vector (``receptune analyze --json``).

    ``problem`` is a :class:`Problem`, a bundled problem's name or a problem file's path;
    ``controller`` a registered structure ("RE", "RD", "PID", "PIDA", ...); ``gains`` a 1-D
    sequence in the controller's parameter order (see :func:`controllers`).  Returns a dict with
    exactly the keys of ``analyze --json``: the Nyquist verdict (``stable``,
    ``open_loop_rhp_poles``, ``encirclements_ccw``), the achieved ``ms``, ``gain_margins_db``,
    ``phase_margins_deg``, Mt, the noise gain, and for matrix plants the closed-loop roots and the
    time-domain indices.  Figures that are not finite are ``None`` (JSON null), as in the CLI.
    ``derivative_on`` ("measurement", the default, or "error") is the shorthand for the setpoint
    weight c in {0, 1}; ``setpoint_weights`` = (b, c) or "b,c" gives both (MATLAB pid2,
    docs/method.md section 2); they change the time-domain indices, never the loop.
    ``saturation`` (``U`` or ``(lo, hi)``, or the CLI's text ``"U"`` / ``"lo,hi"``) and
    ``anti_windup`` (``"none"``, ``"clamping"``, ``"back-calculation[:Tt]"``) limit the actuator
    in the time-domain indices, as ``--saturation`` / ``--anti-windup``.
    The computation runs without the GIL.
    """
    return _core.analyze(problem, controller, gains, ms=ms, derivative_on=derivative_on,
                         setpoint_weights=setpoint_weights, horizon=horizon,
                         scenario=scenario, noise_filter=noise_filter, saturation=saturation,
                         anti_windup=anti_windup)


def simulate(problem, controller, gains, scenario=None, horizon=None, *, derivative_on=None, setpoint_weights=None,
             steps_per_delay=None, output_row=None, record_every=None, saturation=None, anti_windup=None):
    """Exact time-domain simulation of the delayed closed loop (``receptune simulate --json``).

    Returns the dict of ``simulate --json`` (indices ``iae``, ``ise``, ``itae``, ``itse``,
    ``overshoot``, ``settling_time``, ...; ``impulses``) plus the recorded series as numpy arrays:
    ``t``, ``r``, ``y``, ``e``, ``u`` (controller output), ``w`` (plant input u(t - tau) + d) and
    ``x``, ``xdot`` (shape (len(t), n)).  ``record_every`` thins the series (every k-th step).
    ``saturation`` / ``anti_windup`` as in :func:`analyze`.  The computation runs without the GIL.
    """
    return _core.simulate(problem, controller, gains, scenario, horizon, derivative_on=derivative_on,
                          setpoint_weights=setpoint_weights,
                          steps_per_delay=steps_per_delay, output_row=output_row, record_every=record_every,
                          saturation=saturation, anti_windup=anti_windup)


def design(problem, controller, optimizer=None, formulation=None, objective=None, ms=None, seed=None,
           budget=None, *, threads=None, initial=None, optimizer_options=None, **options):
    """Search gains with an optimizer and verify the winner exactly (``receptune design --json``).

    Defaults come from the problem's ``[design]`` table, as in the CLI (``seed`` then defaults to
    the table's, else 1).  ``options`` are the other design keys of the CLI and of bench suites:
    ``scenario``, ``horizon``, ``alpha``, ``derivative_on``, ``setpoint_weights`` ((b, c)), ``time_limit``,
    ``seeds``, ``tangency_tol``, ``mt``, ``min_damping``, ``max_effort``, ``noise_gain``, ``noise_filter``,
    ``seeding``, ``saturation`` (``U``, ``(lo, hi)`` or text), ``anti_windup``;
    ``threads`` evaluate a population's generation in parallel (``--threads``; None: all cores;
    the result is the same for any number); ``optimizer_options`` the optimizer's hyperparameters (``{"pop": 40}``, as ``--option pop=40``).
    Returns the ``result.json`` content with ``gains``, ``lower`` and ``upper`` as numpy arrays.
    A design that fails its constraints is returned with ``success`` False and the reason in
    ``failure`` (the CLI's exit code 1), not raised.  Runs without the GIL.
    """
    return _core.design(problem, controller, optimizer, formulation, objective, ms, seed, budget, threads, initial,
                        dict(optimizer_options or {}), dict(options))


def bench(suite_path, out_dir=None, *, jobs=None, resume=False, progress=None):
    """Runs a bench suite (``receptune bench SUITE --out DIR --jobs N [--resume]``).

    Every (cell, seed) run is appended to ``DIR/runs.jsonl`` as it finishes and the summary
    (``summary.md``, ``summary.csv``, pictures) is rebuilt; ``out_dir=None`` is the CLI's default
    folder.  ``jobs`` is the number of worker threads (None: all cores).  ``progress(record)``, when
    given, is called with each finished record (a dict); an exception it raises stops the bench
    and reaches the caller as itself (the records written so far stay; ``resume=True`` goes on).  Returns ``runs_this_session``,
    ``records``, ``wall_seconds`` and the summary's ``files``.  Runs without the GIL.
    """
    return _core.bench(str(suite_path), None if out_dir is None else str(out_dir), jobs=jobs, resume=resume,
                       progress=progress)


def bench_records(out_dir):
    """The records of ``DIR/runs.jsonl`` (the keys of ``result.json`` plus the bench's), as a
    pandas DataFrame when pandas can be imported, else as a list of dicts."""
    records = _core.bench_records(str(out_dir))
    try:
        import pandas
    except ImportError:
        return records
    return pandas.DataFrame.from_records(records)


def register_optimizer(name, factory, *, options=None, description="", uses_constraints=False, replace=False):
    """Makes a Python optimizer available by ``name`` to :func:`design` and :func:`bench` (suite
    ``optimizers = ["name"]``), listed by :func:`optimizers` like a built-in one.

    For every run, ``factory(**opts)`` is called with the run's hyperparameters (``options`` gives
    their names and defaults; a run sets them as ``optimizer_options={...}``, ``--option`` or a
    suite's ``"name.key"``; they enter the bench's config hash) and must return an object with
    ``minimize(problem)``.  ``problem`` is a :class:`ProblemView`: ``dimension``, ``lower``,
    ``upper``, ``bounds``, ``seed``, ``budget``, ``remaining_budget``, ``initial_population``,
    ``fitness(x)`` -> :class:`Evaluation` (``f``, ``c_ineq``, ``c_eq``, ``violation``,
    ``feasible`` and ``fitness``, the one scalar for optimizers without constraints) and
    ``fitness_batch(X)`` -> :class:`BatchEvaluation`.  Every call goes through the run's counting
    gate, as the built-in optimizers' do; past the budget it raises :class:`BudgetExhausted`,
    which ``minimize`` should let propagate (the run then ends as ``budget_exhausted``).
    ``minimize`` may return None, a message, or ``{"status": "converged" | "stalled" | "finished",
    "message": ...}``.  The design's result is always the gate's best point, never what the
    optimizer returns; an exception other than BudgetExhausted ends the run as
    ``optimizer_failed`` with the exception in ``stop_reason``.

    The optimizer's Python code runs with the GIL; evaluations run without it and one at a time
    per run (thread safety "none"), so bench runs with ``jobs > 1`` evaluate in parallel while their
    Python code takes turns.  ``replace=True`` replaces an earlier Python registration of the name.
    """
    _core.register_optimizer(name, factory, options=options, description=description,
                             uses_constraints=uses_constraints, replace=replace)
