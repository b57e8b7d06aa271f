"""The dualadapt command: version, usage, one-line errors before any work, files."""

import json
import os
import stat
import subprocess
import sys
from pathlib import Path

import pytest

import dualadapt as da

ENV = {**os.environ, "MPLBACKEND": "Agg"}

#: Table I, 50 trials, seed 0, --jobs 2 (paper preset), as computed before
#: the package was split into layers (commit d5cd365): the sha256 of
#: costs.csv and the medians of C.
#: Medians of the 50-trial Table I (``dualadapt table1 --trials 50``), made
#: on the AVX-512 development machine (OpenBLAS SkylakeX kernels).
PINNED_MEDIANS = {
    "EKF-HCE": 82.68151462023846,
    "EKF-Cautious": 11.107799478062773,
    "EKF-Dual": 12.95265178763751,
    "UKF-HCE": 78.03221393481068,
    "UKF-Cautious": 15.030555530023744,
    "UKF-Dual": 12.253302744365804,
    "Known-model": 0.3819582093537112,
}
#: Relative tolerance of each pinned median: ten times (or more) the spread
#: that rounding alone causes, measured by docs/experiments/blas_kernel_spread.py
#: across OpenBLAS's Haswell, Sandybridge and Nehalem kernels (and SkylakeX
#: against Haswell, issue 20): EKF and Known-model medians moved by at most
#: 4e-13, the UKF medians by up to 2.2e-4 (UKF-Cautious). The Monte Carlo
#: error of a 50-trial median is about 10%, far above either.
MEDIAN_RTOL = {"EKF": 1e-9, "UKF": 2e-3, "Known-model": 1e-9}
#: Per-trial costs of the rows that rounding barely moves, made on an AMD
#: EPYC (OpenBLAS Haswell kernels): measured spread 5.8e-11 (EKF-Cautious)
#: and 1.6e-15 (Known-model); the other rows' single trials move by up to
#: 17% (one UKF-HCE trial), so they are checked by their medians only.
PER_TRIAL = Path(__file__).parent / "data" / "table1_50_per_trial.csv"
PER_TRIAL_RTOL = {"EKF-Cautious": 1e-8, "Known-model": 1e-12}


def run(*args, umask=None):
    def preexec():
        if umask is not None:
            os.umask(umask)

    return subprocess.run(
        [sys.executable, "-m", "dualadapt", *args],
        capture_output=True,
        text=True,
        env=ENV,
        preexec_fn=preexec,
    )


def test_version_and_help():
    res = run("--version")
    assert res.returncode == 0 and res.stdout.strip() == f"dualadapt {da.__version__}"
    res = run("--help")
    assert res.returncode == 0 and "table1" in res.stdout and "figure2" in res.stdout


def test_bare_command_prints_its_usage(run_cli):
    res = run_cli([])
    assert res.returncode == 2
    assert res.stdout.startswith("usage: dualadapt") and "table1" in res.stdout


def test_every_option_shows_its_default(run_cli):
    out = run_cli(["table1", "--help"]).stdout
    for default in ["(default: 500)", "(default: 0)", "(default: results/table1)"]:
        assert default in " ".join(out.split()), default
    figure2 = run_cli(["figure2", "--help"]).stdout
    assert "(default: fig2.png)" in " ".join(figure2.split())


@pytest.mark.parametrize(
    "args,message",
    [
        (
            ["table1", "--scheduler", "foo"],
            "argument --scheduler: expected 'local-dask' or a Dask scheduler address",
        ),
        (["figure2", "--out", "f2.xyz"], "argument --out: cannot write a '.xyz' image"),
    ],
)
def test_bad_arguments_exit_2_with_one_line(args, message, tmp_path, run_cli):
    res = run_cli(args, cwd=tmp_path)
    assert res.returncode == 2 and message in res.stderr
    assert len(res.stderr.strip().splitlines()) == 1
    assert not list(tmp_path.iterdir())  # nothing was computed or written


def test_resume_with_another_configuration_says_what_differs(tmp_path):
    common = ["table1", "--controllers", "Known-model", "--out", str(tmp_path)]
    assert run(*common, "--trials", "3", "--quiet").returncode == 0
    res = run(*common, "--trials", "4", "--resume", "--quiet")
    assert res.returncode == 2 and "Traceback" not in res.stderr
    assert len(res.stderr.strip().splitlines()) == 1
    assert "differ in trials (3 there, 4 now)" in res.stderr
    res = run(*common, "--trials", "3", "--u-max", "2", "--resume", "--quiet")
    assert "scenario.u_max (4.0 there, 2.0 now)" in res.stderr


def test_y_bound_counts_runaways_and_is_written_in_the_config(tmp_path):
    """--y-bound below the paper's reference (|y_d| reaches 0.86) makes every
    Known-model trial a runaway; 'none' counts none; the bound is in
    config.json and so in the resume fingerprint."""
    common = ["table1", "--controllers", "Known-model", "--trials", "3", "--quiet"]
    res = run(*common, "--y-bound", "0.5", "--out", str(tmp_path / "tight"))
    assert res.returncode == 0, res.stderr
    assert "| Known-model |" in res.stdout and "output bound 0.5)" in res.stdout
    row = next(r for r in res.stdout.splitlines() if r.startswith("| Known-model"))
    assert row.split("|")[6].strip() == "3"  # Diverged
    costs = (tmp_path / "tight" / "costs.csv").read_text().splitlines()[1:]
    assert [c.split(",")[-1] for c in costs] == ["1", "1", "1"]
    assert all(0 < float(c.split(",")[3]) < 1 for c in costs)  # the real costs
    cfg = json.loads((tmp_path / "tight" / "config.json").read_text())
    assert cfg["scenario"]["y_bound"] == 0.5
    res = run(*common, "--y-bound", "none", "--out", str(tmp_path / "none"))
    assert res.returncode == 0, res.stderr
    cfg = json.loads((tmp_path / "none" / "config.json").read_text())
    assert cfg["scenario"]["y_bound"] is None
    assert "output bound none)" in (tmp_path / "none" / "table1.md").read_text()
    res = run(*common, "--out", str(tmp_path / "tight"), "--resume")
    assert res.returncode == 2
    assert "scenario.y_bound (0.5 there, 37.29" in res.stderr
    res = run(*common, "--y-bound", "-1", "--out", str(tmp_path / "bad"))
    assert res.returncode == 2 and len(res.stderr.strip().splitlines()) == 1
    assert "argument --y-bound: expected a positive number, got '-1'" in res.stderr


def test_figure2_reports_the_path_it_wrote(tmp_path):
    res = run("figure2", "--out", str(tmp_path / "f2"))
    assert res.returncode == 0, res.stderr
    assert (
        f"wrote {tmp_path / 'f2.png'} and {tmp_path / 'f2_controls.png'}" in res.stdout
    )
    assert (tmp_path / "f2.png").stat().st_size > 0


def test_result_files_follow_the_umask(tmp_path):
    res = run(
        "table1",
        "--trials",
        "2",
        "--controllers",
        "Known-model",
        "--out",
        str(tmp_path),
        "--quiet",
        umask=0o027,
    )
    assert res.returncode == 0, res.stderr
    for name in ["costs.csv", "config.json", "table1.csv", "table1.md"]:
        assert stat.S_IMODE((tmp_path / name).stat().st_mode) == 0o640, name


def test_table1_numbers_are_pinned(tmp_path):
    """The 50-trial Table I is what it was before the redesign, to the
    spread that other BLAS kernels cause (never its bits: they belong to
    one machine; benchmarks/bench_compare.py --bits compares those)."""
    res = run(
        "table1", "--trials", "50", "--jobs", "2", "--out", str(tmp_path), "--quiet"
    )
    assert res.returncode == 0, res.stderr
    rows = [
        line.split(",")
        for line in (tmp_path / "costs.csv").read_text().splitlines()[1:]
    ]
    costs = {}
    for name, trial, _, cost, diverged in rows:
        costs.setdefault(name, {})[int(trial)] = float(cost)
        assert diverged == "0", (name, trial)  # far inside the output bound
    for name, median in PINNED_MEDIANS.items():
        ordered = sorted(costs[name].values())
        assert len(ordered) == 50
        ours = 0.5 * (ordered[24] + ordered[25])  # the median of 50, by hand
        rtol = MEDIAN_RTOL[name] if name in MEDIAN_RTOL else MEDIAN_RTOL[name[:3]]
        assert ours == pytest.approx(median, rel=rtol), name
    reference = [line.split(",") for line in PER_TRIAL.read_text().splitlines()[1:]]
    assert len(reference) == 100
    for name, trial, cost in reference:
        assert costs[name][int(trial)] == pytest.approx(
            float(cost), rel=PER_TRIAL_RTOL[name]
        ), (name, trial)


@pytest.mark.parametrize("command", [[], ["table1"], ["study"], ["figure2"]])
def test_help_never_breaks_a_name_at_its_hyphen(command, run_cli, monkeypatch):
    """Narrow help wraps between words only: "NN-GD-CE" stays one word."""
    monkeypatch.setenv("COLUMNS", "50")
    res = run_cli([*command, "--help"])
    assert res.returncode == 0
    words = [w.strip(",.()") for w in res.stdout.split()]
    assert not [w for w in words if w.endswith("-")], res.stdout
    if command in (["table1"], ["study"]):
        for name in da.study.ALL_CONTROLLERS:
            assert name in words, name


def test_an_unknown_controller_gets_a_did_you_mean(tmp_path, run_cli):
    res = run_cli(["table1", "--controllers", "ukf-dual"], cwd=tmp_path)
    assert res.returncode == 2 and "unknown controller 'ukf-dual'" in res.stderr
    assert res.stderr.strip().endswith("Did you mean 'UKF-Dual'?")
    assert len(res.stderr.strip().splitlines()) == 1
    assert not list(tmp_path.iterdir())
