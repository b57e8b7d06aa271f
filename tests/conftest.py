import os

import numpy as np
import pytest

#: DUALADAPT_FULL=1 runs the tests marked ``slow`` at full size; CI runs
#: them reduced (setup.cfg declares the marker).
FULL = os.environ.get("DUALADAPT_FULL") == "1"


@pytest.fixture
def rng():
    return np.random.default_rng(20261214)


def random_spd(rng, n, scale=1.0):
    """A well-conditioned random symmetric positive definite matrix."""
    A = rng.normal(size=(n, n))
    return scale * (A @ A.T / n + 0.5 * np.eye(n))


@pytest.fixture
def full_size():
    """``full_size(reduced=..., full=...)``: the size a slow test runs at."""

    def pick(*, reduced, full):
        return full if FULL else reduced

    return pick


@pytest.fixture
def run_cli(capsys, monkeypatch):
    """``run_cli(args, cwd=None)``: ``dualadapt ARGS`` in this process.

    For the error paths, whose point is the exit code and the one-line
    message: a subprocess would spend some 3 s importing python-control
    for each. Returns a ``subprocess.CompletedProcess`` (returncode, stdout,
    stderr). The environment the console script sets is restored after.
    """
    import subprocess

    from dualadapt import cli

    def run(args, cwd=None):
        monkeypatch.setenv("MPLBACKEND", "Agg")
        # argparse's width: a subprocess on a pipe gets 80 columns
        monkeypatch.setenv("COLUMNS", os.environ.get("COLUMNS", "80"))
        monkeypatch.setenv(
            "OPENBLAS_NUM_THREADS", os.environ.get("OPENBLAS_NUM_THREADS", "1")
        )
        if cwd is not None:
            monkeypatch.chdir(cwd)
        capsys.readouterr()  # what came before
        try:
            code = cli.main(list(args))
        except SystemExit as stop:  # argparse's usage errors
            code = stop.code
        out = capsys.readouterr()
        return subprocess.CompletedProcess(args, code, out.out, out.err)

    return run
