"""receptune: robust controllers for vibrating structures with a time delay, from Python.

The C++ library does the work (the exact Nyquist analysis, the delayed simulation, the design
with an optimizer plugin); this package calls it in-process. The dicts returned by
:func:`analyze`, :func:`simulate` and :func:`design` are built by the same library code as the
CLI's ``--json`` output and ``result.json``, so they have the same keys and values.

Every failure the CLI would report as ``receptune: error: MESSAGE`` raises :class:`Error`
(a :class:`ValueError`) with that MESSAGE.  See docs/python.md for a worked session.
"""

from ._receptune import (  # noqa: F401  (re-exported API)
    Error,
    Problem,
    __version__,
    controllers,
    load_plugin,
    load_problem,
    loaded_plugins,
    loop_frequency_response,
    optimizers,
    problems,
)
from . import _receptune as _core

__all__ = [
    "Error",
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


def analyze(problem, controller, gains, *, ms=None, derivative_on="measurement", horizon=None,
            scenario=None, noise_filter=None):
    """The exact verified analysis of one gain vector (``receptune analyze --json``).

    ``problem`` is a :class:`Problem`, a bundled problem's name or a problem file's path;
    ``controller`` a registered structure ("RE", "RD", "PID", "PIDA", ...); ``gains`` a 1-D
    sequence in the controller's parameter order (see :func:`controllers`).  Returns a dict with
    exactly the keys of ``analyze --json``: the Nyquist verdict (``stable``,
    ``open_loop_rhp_poles``, ``encirclements_ccw``), the achieved ``ms``, ``gain_margins_db``,
    ``phase_margins_deg``, Mt, the noise gain, and for matrix plants the closed-loop roots and the
    time-domain indices.  Figures that are not finite are ``None`` (JSON null), as in the CLI.
    The computation runs without the GIL.
    """
    return _core.analyze(problem, controller, gains, ms=ms, derivative_on=derivative_on, horizon=horizon,
                         scenario=scenario, noise_filter=noise_filter)


def simulate(problem, controller, gains, scenario=None, horizon=None, *, derivative_on="measurement",
             steps_per_delay=None, output_row=None, record_every=None):
    """Exact time-domain simulation of the delayed closed loop (``receptune simulate --json``).

    Returns the dict of ``simulate --json`` (indices ``iae``, ``ise``, ``itae``, ``itse``,
    ``overshoot``, ``settling_time``, ...; ``impulses``) plus the recorded series as numpy arrays:
    ``t``, ``r``, ``y``, ``e``, ``u`` (controller output), ``w`` (plant input u(t - tau) + d) and
    ``x``, ``xdot`` (shape (len(t), n)).  ``record_every`` thins the series (every k-th step).
    The computation runs without the GIL.
    """
    return _core.simulate(problem, controller, gains, scenario, horizon, derivative_on=derivative_on,
                          steps_per_delay=steps_per_delay, output_row=output_row, record_every=record_every)


def design(problem, controller, optimizer=None, formulation=None, objective=None, ms=None, seed=None,
           budget=None, *, initial=None, optimizer_options=None, **options):
    """Search gains with an optimizer and verify the winner exactly (``receptune design --json``).

    Defaults come from the problem's ``[design]`` table, as in the CLI (``seed`` then defaults to
    the table's, else 1).  ``options`` are the other design keys of the CLI and of bench suites:
    ``scenario``, ``horizon``, ``alpha``, ``derivative_on``, ``time_limit``, ``seeds``,
    ``tangency_tol``, ``mt``, ``min_damping``, ``max_effort``, ``noise_gain``, ``noise_filter``;
    ``optimizer_options`` the optimizer's hyperparameters (``{"pop": 40}``, as ``--option pop=40``).
    Returns the ``result.json`` content with ``gains``, ``lower`` and ``upper`` as numpy arrays.
    A design that fails its constraints is returned with ``success`` False and the reason in
    ``failure`` (the CLI's exit code 1), not raised.  Runs without the GIL.
    """
    return _core.design(problem, controller, optimizer, formulation, objective, ms, seed, budget, initial,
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
