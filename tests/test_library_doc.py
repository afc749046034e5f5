"""docs/library.md is a worked session: its ``>>>`` examples run as doctests, so the page stays true."""

from __future__ import annotations

import doctest
import shutil
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]


def test_library_walkthrough_runs(tmp_path, monkeypatch):
    import matplotlib

    matplotlib.use("Agg")
    shutil.copytree(REPO / "configs", tmp_path / "configs")
    monkeypatch.chdir(tmp_path)
    result = doctest.testfile(str(REPO / "docs" / "library.md"), module_relative=False,
                              optionflags=doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE, raise_on_error=False)
    assert result.attempted > 30
    assert result.failed == 0, f"{result.failed} of {result.attempted} examples in docs/library.md failed (see above)"
