"""bench and bench_records through Python: the same records as `receptune bench`."""
import json

import pytest

import receptune
from conftest import assert_same_record, cli_error_message

SUITE = """
name = "py-small"
seeds = [1, 2]
[budget]
evaluations = 300
[[cells]]
problem = "mass_spring_1dof"
controller = "RE"
formulation = "F1"
optimizers = ["de", "pso"]
"""


def records_by_key(records):
    return {(r["cell"], r["seed"], r["optimizer"]): r for r in records}


def test_bench_records_match_cli(cli, tmp_path):
    suite = tmp_path / "small.toml"
    suite.write_text(SUITE)
    seen = []
    out = receptune.bench(suite, tmp_path / "py", jobs=2, progress=seen.append)
    assert out["runs_this_session"] == 4 and out["records"] == 4 and len(seen) == 4
    cli("bench", str(suite), "--jobs", "1", "--out", str(tmp_path / "cli"))
    with open(tmp_path / "cli" / "runs.jsonl") as f:
        cli_records = records_by_key(json.loads(l) for l in f if l.strip())
    py_records = receptune.bench_records(tmp_path / "py")
    if not isinstance(py_records, list):  # pandas DataFrame
        py_records = py_records.to_dict("records")
    py_records = records_by_key(py_records)
    assert cli_records.keys() == py_records.keys()
    for k in cli_records:
        # The timing fields of receptune/bench/runner.hpp depend on the machine, not on the suite and
        # seed; `threads` is the provenance's worker count (2 here, 1 for the CLI run).
        assert_same_record(cli_records[k], py_records[k],
                           ignore=("search_wall_time_s", "run_wall_time_s", "finished_at", "threads"))
        assert py_records[k]["threads"] == 2
        assert py_records[k]["evaluations"] <= 300


def test_bench_errors_have_the_cli_message(cli, tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text(SUITE.replace('"de", "pso"', '"no-such-optimizer"'))
    for suite in (tmp_path / "missing.toml", bad):
        with pytest.raises(receptune.Error) as e:
            receptune.bench(suite, tmp_path / "o")
        assert str(e.value) == cli_error_message(cli("bench", str(suite), "--out", str(tmp_path / "c"), expect_ok=False))
    for jobs in (0, -1, 2000):
        with pytest.raises(receptune.Error, match="jobs must be between 1 and 1024"):
            receptune.bench(bad, tmp_path / "o3", jobs=jobs)
    with pytest.raises(receptune.Error, match="jobs: expected an integer"):
        receptune.bench(bad, tmp_path / "o3", jobs=1.5)


class Stop(Exception):
    pass


@pytest.mark.parametrize("jobs", [1, 2])
def test_an_exception_in_progress_reaches_the_caller_as_itself(tmp_path, jobs):
    suite = tmp_path / "small.toml"
    suite.write_text(SUITE)
    calls = []

    def progress(record):
        calls.append(record["seed"])
        raise Stop(f"stopped after seed {record['seed']}")

    with pytest.raises(Stop, match="stopped after seed") as e:
        receptune.bench(suite, tmp_path / "py", jobs=jobs, progress=progress)
    assert e.value.__traceback__ is not None
    assert len(calls) == 1  # not called again once it has raised
    # The bench stopped: fewer runs than the suite's 4 (a second worker may finish its current run).
    done = receptune.bench_records(tmp_path / "py")
    assert 1 <= len(done) <= jobs
    # ... and resume=True runs the rest.
    out = receptune.bench(suite, tmp_path / "py", jobs=jobs, resume=True)
    assert out["records"] == 4 and out["runs_this_session"] == 4 - len(done)
