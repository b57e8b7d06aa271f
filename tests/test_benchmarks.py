"""The asv suite in benchmarks/ imports and is discovered (a broken benchmark fails CI)."""

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent


def find_asv() -> str | None:
    """asv of the interpreter running the tests: the script next to
    ``sys.executable`` (a venv's bin/, which need not be on PATH), else on
    PATH."""
    here = Path(sys.executable).parent / ("asv.exe" if os.name == "nt" else "asv")
    return str(here) if here.is_file() else shutil.which("asv")


def test_asv_check_finds_no_problems():
    asv = find_asv()
    if asv is None:
        pytest.skip(
            f"asv is neither next to {sys.executable} nor on PATH: "
            "pip install '.[test]' installs it"
        )
    res = subprocess.run(
        [asv, "check", "--python=same"],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert res.returncode == 0, res.stdout + res.stderr
    assert "No problems found" in res.stdout
