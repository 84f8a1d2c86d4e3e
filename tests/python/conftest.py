"""Shared helpers of the Python tests: the CLI beside the module, and record comparison."""
import json
import math
import os
import subprocess

import numpy as np
import pytest

# ctest sets RECEPTUNE_BINARY to the `receptune` tool of the same build (python/CMakeLists.txt).
CLI = os.environ.get("RECEPTUNE_BINARY", "")


@pytest.fixture(scope="session")
def cli():
    if not CLI or not os.path.exists(CLI):
        pytest.fail("RECEPTUNE_BINARY must name the receptune tool of this build (ctest sets it)")

    def run(*args, expect_ok=True):
        p = subprocess.run([CLI, *args], capture_output=True, text=True, timeout=600)
        if expect_ok and p.returncode != 0:
            raise AssertionError(f"receptune {' '.join(args)} failed ({p.returncode}): {p.stderr}")
        return p

    return run


def cli_error_message(proc):
    """The MESSAGE of the CLI's `receptune: error: MESSAGE` line."""
    prefix = "receptune: error: "
    lines = [l for l in proc.stderr.splitlines() if l.startswith(prefix)]
    assert len(lines) == 1, proc.stderr
    return lines[0][len(prefix):]


def plain(x):
    """numpy arrays -> lists, recursively (the CLI's JSON has lists)."""
    if isinstance(x, np.ndarray):
        return x.tolist()
    if isinstance(x, dict):
        return {k: plain(v) for k, v in x.items()}
    if isinstance(x, list):
        return [plain(v) for v in x]
    return x


def assert_same_record(cli_record, py_record, ignore=()):
    """Same keys and the same values, bit for bit, except the named keys (e.g. wall-clock times)
    and any key whose name says it is a time measurement (`*seconds*`, `wall_time_s`)."""
    def skip(k):
        return k in ignore or "seconds" in k or k == "wall_time_s"

    def walk(a, b, path):
        if isinstance(a, dict):
            assert isinstance(b, dict), path
            ka = {k for k in a if not skip(k)}
            kb = {k for k in b if not skip(k)}
            assert ka == kb, f"{path}: keys only in CLI {sorted(ka - kb)}, only in Python {sorted(kb - ka)}"
            for k in ka:
                walk(a[k], b[k], f"{path}.{k}")
        elif isinstance(a, list):
            assert isinstance(b, list) and len(a) == len(b), path
            for i, (x, y) in enumerate(zip(a, b)):
                walk(x, y, f"{path}[{i}]")
        elif isinstance(a, float) or isinstance(b, float):
            # The same library code computes both: the values agree exactly (JSON text keeps every
            # bit of a double).
            assert a == b or (math.isnan(a) and math.isnan(b)), f"{path}: CLI {a!r} vs Python {b!r}"
        else:
            assert a == b, f"{path}: CLI {a!r} vs Python {b!r}"

    walk(cli_record, plain(py_record), "record")


def cli_json(proc):
    return json.loads(proc.stdout)
