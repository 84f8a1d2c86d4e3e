"""bench and bench_records through Python: the same records as `receptune bench`."""
import json

import pytest

import receptune
from conftest import assert_same_record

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
        # The timing fields of receptune/bench/runner.hpp depend on the machine, not on the suite and seed.
        assert_same_record(cli_records[k], py_records[k], ignore=("search_wall_time_s", "run_wall_time_s", "finished_at"))
        assert py_records[k]["evaluations"] <= 300


def test_bench_errors(tmp_path):
    with pytest.raises(receptune.Error):
        receptune.bench(tmp_path / "missing.toml", tmp_path / "o")
    bad = tmp_path / "bad.toml"
    bad.write_text(SUITE.replace('"de", "pso"', '"no-such-optimizer"'))
    with pytest.raises(receptune.Error):
        receptune.bench(bad, tmp_path / "o2")
    with pytest.raises(receptune.Error):
        receptune.bench(bad, tmp_path / "o3", jobs=-1)
