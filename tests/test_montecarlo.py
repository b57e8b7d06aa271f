import json
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

import dualadapt as da
from dualadapt import study as mc

SHORT = da.PAPER.with_(n_steps=30)
NAMES = ["UKF-Dual", "EKF-HCE", "Known-model"]


def test_trial_seed_is_the_spawned_child():
    children = np.random.SeedSequence(3).spawn(5)
    for i, child in enumerate(children):
        a = np.random.default_rng(mc.trial_seed(3, i)).random(4)
        np.testing.assert_array_equal(a, np.random.default_rng(child).random(4))


def test_units_match_single_trial_simulation():
    """A batched unit gives each trial's cost as simulate() does alone."""
    cost, diverged = mc.run_unit("UKF-Dual", SHORT, 0, [0, 1, 2])
    assert not diverged.any()
    for i in range(3):
        single = da.simulate(
            SHORT.with_(estimator="ukf", mode="dual"), mc.trial_seed(0, i)
        )
        assert cost[i] == pytest.approx(float(single.cost), rel=1e-6)


def test_common_random_numbers_across_controllers():
    z_ukf, e_ukf = da.draw_trial_inputs(mc.trial_seed(0, 4), 65, 2, 30, 0.0015)
    _, e_known = da.draw_trial_inputs(mc.trial_seed(0, 4), 1, 2, 30, 0.0015)
    np.testing.assert_array_equal(e_ukf, e_known)


def test_costs_identical_across_jobs_and_dask(tmp_path):
    pytest.importorskip("dask.distributed")
    kw = dict(controllers=NAMES, scenario=SHORT, chunk=2, seed=11)
    one = mc.run_table1(5, jobs=1, out=tmp_path / "j1", **kw)
    two = mc.run_table1(5, jobs=2, out=tmp_path / "j2", **kw)
    dask = mc.run_table1(5, jobs=2, scheduler="local-dask", out=tmp_path / "dk", **kw)
    ref = (tmp_path / "j1" / "costs.csv").read_bytes()
    assert (tmp_path / "j2" / "costs.csv").read_bytes() == ref
    assert (tmp_path / "dk" / "costs.csv").read_bytes() == ref
    assert len(ref.decode().splitlines()) == 1 + 5 * len(NAMES)
    for name in NAMES:
        np.testing.assert_array_equal(one.costs[name], two.costs[name])
        np.testing.assert_array_equal(one.costs[name], dask.costs[name])


def test_summary_statistics_are_those_of_the_costs():
    res = mc.run_table1(8, controllers=["EKF-Dual"], scenario=SHORT, jobs=1, chunk=3)
    c = res.costs["EKF-Dual"]
    row = res.summary[0]
    assert row["median"] == pytest.approx(np.median(c))
    assert row["mean"] == pytest.approx(np.mean(c))
    assert row["variance"] == pytest.approx(np.var(c, ddof=1))
    assert row["median_ci_low"] <= row["median"] <= row["median_ci_high"]
    assert row["trials"] == 8 and row["diverged"] == 0


def test_paired_comparison_against_scipy():
    from scipy.stats import wilcoxon

    rng = np.random.default_rng(0)
    a, b = rng.gamma(2, 1, 40), rng.gamma(2, 1.3, 40)
    out = mc.paired_comparison(a, b)
    assert out["better"] == pytest.approx(np.mean(a < b))
    assert out["p_value"] == pytest.approx(wilcoxon(a - b).pvalue)


def test_paired_comparison_leaves_out_trials_flagged_diverged():
    """A runaway keeps its finite cost: its flag, not its cost, takes it out."""
    from scipy.stats import wilcoxon

    rng = np.random.default_rng(1)
    a, b = rng.gamma(2, 1, 40), rng.gamma(2, 1.3, 40)
    a[3], b[7], b[9] = 3.3e5, 8e8, np.inf  # A's trial 3, B's 7 and 9 diverged
    div_a, div_b = np.zeros(40, bool), np.zeros(40, bool)
    div_a[3], div_b[[7, 9]] = True, True
    out = mc.paired_comparison(a, b, diverged_a=div_a, diverged_b=div_b)
    keep = ~div_a & ~div_b
    assert out["n"] == 37
    assert out["p_value"] == pytest.approx(wilcoxon(a[keep] - b[keep]).pvalue)
    # A better in the kept trials where it is lower, and where only B diverged
    assert out["better"] == pytest.approx((np.sum((a < b)[keep]) + 2) / 40)
    # without the flags only the inf counts as diverged
    assert mc.paired_comparison(a, b)["n"] == 39


def test_a_result_scores_a_diverged_trial_as_inf_and_leaves_its_costs():
    finite = np.array([3.0, 1.0, 8e8, 2.0])  # trial 2 ran away with a finite cost
    flags = np.array([False, False, True, False])
    result = mc.StudyResult({"A": finite.copy()}, {"A": flags}, [], [], {})
    np.testing.assert_array_equal(result.diverged_as_inf("A"), [3.0, 1.0, np.inf, 2.0])
    assert result.median_diverged_as_inf("A") == 2.5  # of 1, 2, 3, inf
    np.testing.assert_array_equal(result.costs["A"], finite)
    flags[[0, 3]] = True  # three of four diverged: the median is inf
    assert result.median_diverged_as_inf("A") == np.inf
    with pytest.raises(ValueError, match="controller"):
        result.diverged_as_inf("B")


def _faulty_noise(bad_trial, where):
    real = mc.trial_noise

    def draw(noise_seq, *args):
        noise = real(noise_seq, *args)
        if noise_seq.spawn_key[:1] == (bad_trial,):
            noise = noise.copy()
            noise[:, where] = np.nan if where < noise.shape[1] - 2 else np.inf
        return noise

    return draw


@pytest.mark.parametrize("where", [5, 28])
def test_divergent_trial_is_recorded_and_does_not_stop_the_run(
    monkeypatch, tmp_path, where
):
    """A lost-cause trial (NaN mid-run, or an overflow at the end) is marked."""
    monkeypatch.setattr(mc.montecarlo, "trial_noise", _faulty_noise(2, where))
    res = mc.run_table1(
        4, controllers=["UKF-Dual"], scenario=SHORT, jobs=1, out=tmp_path
    )
    cost, div = res.costs["UKF-Dual"], res.diverged["UKF-Dual"]
    np.testing.assert_array_equal(div, [False, False, True, False])
    assert cost[2] == np.inf and np.isfinite(cost[[0, 1, 3]]).all()
    monkeypatch.undo()
    for i in (0, 1, 3):  # the others are what they are without the fault
        alone = mc.run_unit("UKF-Dual", SHORT, 0, [i])[0][0]
        assert cost[i] == pytest.approx(alone, rel=1e-6)
    assert res.summary[0]["diverged"] == 1
    rows = (tmp_path / "costs.csv").read_text().splitlines()
    assert rows[3] == "UKF-Dual,2,0,inf,1"
    summary_row = da.report.table1_csv(res).splitlines()[1].split(",")
    assert summary_row[0] == "UKF-Dual" and summary_row[-1] == "1"


def _cli(*args):
    return [sys.executable, "-m", "dualadapt.cli", "table1", *args]


def test_kill_and_resume_gives_the_same_costs(tmp_path):
    args = [
        "--trials",
        "24",
        "--chunk",
        "3",
        "--controllers",
        "UKF-Dual,Known-model",
        "--jobs",
        "1",
        "--quiet",
    ]
    full = tmp_path / "full"
    subprocess.run(_cli(*args, "--out", str(full)), check=True, capture_output=True)
    part = tmp_path / "part"
    proc = subprocess.Popen(
        _cli(*args, "--out", str(part)),
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline:
        if len(list((part / "chunks").glob("*.json"))) >= 3:
            break
        time.sleep(0.02)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    done = len(list((part / "chunks").glob("*.json")))
    assert 3 <= done < 16, "the kill should land mid-run"
    assert not (part / "costs.csv").exists()
    subprocess.run(
        _cli(*args, "--out", str(part), "--resume"), check=True, capture_output=True
    )
    assert (part / "costs.csv").read_bytes() == (full / "costs.csv").read_bytes()


def test_resume_refuses_other_configuration(tmp_path):
    mc.run_table1(2, controllers=["Known-model"], scenario=SHORT, jobs=1, out=tmp_path)
    with pytest.raises(ValueError, match="'resume' parameter"):
        mc.run_table1(
            3,
            controllers=["Known-model"],
            scenario=SHORT,
            jobs=1,
            out=tmp_path,
            resume=True,
        )


def test_cli_writes_the_five_files_and_seven_rows(tmp_path, capsys):
    from dualadapt.cli import main

    rc = main(
        [
            "table1",
            "--trials",
            "3",
            "--chunk",
            "3",
            "--jobs",
            "2",
            "--out",
            str(tmp_path),
            "--quiet",
        ]
    )
    assert rc == 0
    for name in ["costs.csv", "table1.csv", "table1.md", "config.json", "costs.png"]:
        assert (tmp_path / name).stat().st_size > 0
    rows = (tmp_path / "table1.csv").read_text().splitlines()
    assert [r.split(",")[0] for r in rows[1:]] == list(mc.CONTROLLERS)
    assert len((tmp_path / "costs.csv").read_text().splitlines()) == 1 + 3 * 7
    config = json.loads((tmp_path / "config.json").read_text())
    assert config["scenario"]["u_max"] == 4.0 and "numpy" in config["versions"]
    out = capsys.readouterr().out
    assert "| UKF-Dual |" in out and "74.18" in out  # the paper's numbers beside ours


@pytest.mark.parametrize(
    "args,message",
    [
        (
            ["--trials", "-3"],
            "argument --trials: expected a positive integer, got '-3'",
        ),
        (["--controllers", "UKF-Bold"], "unknown controller 'UKF-Bold'"),
        (["--u-max", "0"], "argument --u-max: expected a positive number"),
        (["--out", "/proc/nope/t1"], "argument --out: cannot write to /proc/nope/t1"),
    ],
)
def test_cli_bad_arguments_exit_2_with_one_line(args, message, run_cli):
    res = run_cli(["table1", *args])
    assert res.returncode == 2
    assert message in res.stderr
    assert len(res.stderr.strip().splitlines()) == 1 and "Traceback" not in res.stderr


def test_rls_ce_runs_in_the_table_on_the_same_trials():
    res = mc.run_table1(4, controllers=["RLS-CE", "UKF-Dual"], scenario=SHORT, jobs=1)
    plant = SHORT.plant()
    ctrl = mc.build_controller("RLS-CE", SHORT)
    for i in range(4):
        _, noise = da.scenario_inputs(SHORT, mc.trial_seed(0, i), 1)
        alone = da.run_closed_loop(plant, ctrl, SHORT.reference(), noise)
        assert res.costs["RLS-CE"][i] == pytest.approx(float(alone.cost), rel=1e-9)
    assert any(p["b"] == "RLS-CE" for p in res.pairs)


def test_build_controller_passes_settings_to_the_baselines_and_refuses_them_elsewhere():
    default = mc.build_controller("MRAC", SHORT).policy
    tuned = mc.build_controller("MRAC", SHORT, gamma=0.1, alpha=1.0).policy
    assert (tuned.gamma, tuned.alpha) == (0.1, 1.0) != (default.gamma, default.alpha)
    assert (tuned.u_max, tuned.offset) == (default.u_max, default.offset)
    with pytest.raises(TypeError, match="'settings' parameter of build_controller"):
        mc.build_controller("UKF-Dual", SHORT, gamma=0.1)


class _Breaking:
    """A policy wrapper that raises ``error`` once |y| exceeds ``limit``."""

    def __init__(self, policy, error, limit):
        self._policy, self._error, self._limit = policy, error, limit

    def __getattr__(self, name):
        return getattr(self._policy, name)

    def advance(self, state, y, y_d):
        if np.nanmax(np.abs(y)) > self._limit:
            raise self._error("breakdown")
        return self._policy.advance(state, y, y_d)


def _register_breaking(monkeypatch, error, limit):
    from dualadapt.study import registry

    def factory(scenario):
        ctrl = da.build_controller("Known-model", scenario)
        ctrl._policy = _Breaking(ctrl.policy, error, limit)
        return ctrl

    monkeypatch.setitem(registry._FACTORIES, "Breaking", factory)


def _loud_noise(bad_trial):
    real = mc.trial_noise

    def draw(noise_seq, *args):
        noise = real(noise_seq, *args)
        return 100.0 * noise if noise_seq.spawn_key[:1] == (bad_trial,) else noise

    return draw


def test_a_numerical_breakdown_is_recorded_as_divergence(monkeypatch):
    _register_breaking(monkeypatch, np.linalg.LinAlgError, limit=2.0)
    monkeypatch.setattr(mc.montecarlo, "trial_noise", _loud_noise(1))
    cost, diverged = mc.run_unit("Breaking", SHORT, 0, [0, 1, 2])
    np.testing.assert_array_equal(diverged, [False, True, False])
    known, _ = mc.run_unit("Known-model", SHORT, 0, [0, 2])
    np.testing.assert_array_equal(cost[[0, 2]], known)


def test_a_programming_error_fails_the_run_with_its_traceback(monkeypatch):
    _register_breaking(monkeypatch, ValueError, limit=2.0)
    monkeypatch.setattr(mc.montecarlo, "trial_noise", _loud_noise(1))
    with pytest.raises(ValueError, match="breakdown"):
        mc.run_unit("Breaking", SHORT, 0, [0, 1, 2])
    with pytest.raises(ValueError, match="breakdown"):
        mc.run_table1(3, controllers=["Breaking"], scenario=SHORT, jobs=1)


def test_default_jobs_without_sched_getaffinity(monkeypatch):
    monkeypatch.delattr(mc.executors.os, "sched_getaffinity", raising=False)
    monkeypatch.delattr(mc.executors.os, "process_cpu_count", raising=False)
    monkeypatch.setattr(mc.executors.os, "cpu_count", lambda: 3)
    assert mc.executors.default_jobs() == 3


def test_trial_streams_do_not_advance_the_seed():
    seed = mc.trial_seed(0, 7)
    first = [np.random.default_rng(q).random() for q in mc.trial_streams(seed)]
    again = [np.random.default_rng(q).random() for q in mc.trial_streams(seed)]
    fresh = [np.random.default_rng(q).random() for q in mc.trial_seed(0, 7).spawn(2)]
    assert first == again == fresh


def test_median_ci_is_the_exact_order_statistic_interval():
    from math import comb

    from dualadapt.study.statistics import median_ci

    n = 50
    # the largest j with P(B <= j - 1) <= 0.025 for B ~ Binomial(50, 1/2), by hand
    cdf = lambda k: sum(comb(n, i) for i in range(k + 1)) / 2**n  # noqa: E731
    j = max(j for j in range(1, n // 2) if cdf(j - 1) <= 0.025)
    x = np.random.default_rng(0).exponential(size=n)
    lo, hi = median_ci(x)
    assert (lo, hi) == (np.sort(x)[j - 1], np.sort(x)[n - j])
    assert 1 - 2 * cdf(j - 1) >= 0.95 > 1 - 2 * cdf(j)
    assert np.isnan(median_ci(np.arange(5.0))).all()  # too few for 95%
    # coverage of the true median ln 2 of Exp(1), over 2000 samples of 40
    rng = np.random.default_rng(1)
    hits = [
        lo <= np.log(2) <= hi
        for lo, hi in (median_ci(rng.exponential(size=40)) for _ in range(2000))
    ]
    assert np.mean(hits) >= 0.95 - 3 * np.sqrt(0.95 * 0.05 / 2000)
