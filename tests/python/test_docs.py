"""docs/python.md's worked session: every ```python block, run in order in one namespace (a
session), in a temporary folder, with matplotlib's Agg backend. The blocks assert the figures they
print (the paper's margins, the gate's budget), so a wrong document fails here."""
import os
import re
import pathlib

import pytest

DOC = pathlib.Path(os.environ.get("RECEPTUNE_SOURCE_DIR", pathlib.Path(__file__).parents[2])) / "docs" / "python.md"


def blocks():
    return re.findall(r"^```python\n(.*?)^```", DOC.read_text(), flags=re.S | re.M)


def test_the_document_has_a_session():
    assert len(blocks()) >= 4


def test_worked_session_runs(tmp_path, monkeypatch):
    for module in ("matplotlib", "scipy", "pandas"):  # .ci/install-deps installs them
        pytest.importorskip(module, reason=f"{module} is not installed: the worked session is not run")
    monkeypatch.chdir(tmp_path)
    monkeypatch.setenv("MPLBACKEND", "Agg")
    namespace = {"__name__": "docs_python_md"}
    for i, code in enumerate(blocks(), 1):
        exec(compile(code, f"docs/python.md block {i}", "exec"), namespace)
    for picture in ("nyquist.png", "response.png"):
        assert (tmp_path / picture).stat().st_size > 1000
    import receptune
    receptune.unregister_optimizer("scipy-de")
