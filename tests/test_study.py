"""Studies on any plant: Problem + Scenario as data, run_study, dualadapt study."""

import json
import os
import subprocess
import sys
import textwrap

import control as ct
import numpy as np
import pytest

import dualadapt as da
from dualadapt.study import montecarlo

ENV = {**os.environ, "MPLBACKEND": "Agg"}


def tanh_plant(dt):
    return da.affine_plant(
        lambda x: 0.8 * np.tanh(x), lambda x: np.full((*x.shape, 1), 0.5), s=1, dt=dt
    )


def lag_ode(t, x, u, params):
    return -x + np.tanh(x) + u


def sampled_lag(dt):
    sys_ = ct.nlsys(lag_ode, None, inputs=["u[0]"], outputs=["y[0]"], states=1)
    return da.sampled_system(sys_, dt)


def steps(n_samples, dt):
    return np.sign(np.sin(2 * np.pi * 0.5 * dt * np.arange(n_samples)))[None, :]


TANH = da.Problem(
    name="tanh",
    plant=tanh_plant,
    reference=steps,
    s=1,
    n=1,
    p=0,
    dt=0.05,
    n_steps=40,
    noise_var=0.001,
    u_max=3.0,
    source="a test, 2026",
)
LAG = da.Problem(
    name="lag",
    plant=sampled_lag,
    reference=steps,
    s=1,
    n=1,
    p=0,
    dt=0.1,
    n_steps=30,
    noise_var=0.001,
    u_max=3.0,
    source="a test, 2026",
)


def test_a_problem_is_validated_and_serialisable():
    with pytest.raises(ValueError, match="'noise_var' parameter of Problem 'x'"):
        da.Problem(
            name="x",
            plant=tanh_plant,
            reference=steps,
            s=1,
            n=1,
            p=0,
            dt=0.1,
            n_steps=3,
            noise_var=-1.0,
            u_max=None,
            source="-",
        )
    d = da.Scenario.for_problem(TANH).to_dict()
    json.dumps(d)  # config.json
    assert d["problem"]["plant"].endswith("tanh_plant") and d["n_steps"] == 40
    assert d["r"] == 0.001 and d["u_max"] == 3.0


def test_run_study_equals_single_runs_and_returns_a_table():
    res = da.run_study(
        TANH, controllers=["UKF-Dual", "RLS-CE", "Known-model"], trials=4, jobs=1
    )
    sc = da.Scenario.for_problem(TANH)
    for name in ["UKF-Dual", "RLS-CE"]:
        ctrl = da.build_controller(name, sc)
        for t in range(4):
            noise_seq, draw_seq = da.trial_streams(montecarlo.trial_seed(0, t))
            noise = da.trial_noise(noise_seq, 1, sc.n_steps, sc.noise_var)
            alone = da.run_closed_loop(
                sc.plant(), ctrl, sc.reference(), noise, rng=draw_seq
            )
            # the same trial: a batch of 4 and a single run may round apart
            # by BLAS kernel (the batched products; 2.2e-10 for UKF-Dual
            # under Sandybridge's, 0 under Haswell's); another trial's
            # noise or z_0 would differ by tens of percent
            rel = 1e-6 if name == "UKF-Dual" else 1e-10
            assert res.costs[name][t] == pytest.approx(float(alone.cost), rel=rel)
    table = res.table()
    assert list(table["controller"]) == ["UKF-Dual", "RLS-CE", "Known-model"]
    np.testing.assert_allclose(table["median"][1], np.median(res.costs["RLS-CE"]))
    md = da.report.study_md(res)
    assert "# Study 'tanh'" in md and "Source: a test, 2026." in md
    assert "| UKF-Dual | RLS-CE |" in md


def test_a_sampled_continuous_plant_runs_batched_and_refuses_known_model():
    res = da.run_study(LAG, controllers=["UKF-Dual", "EKF-HCE"], trials=3, jobs=1)
    assert np.all(np.isfinite(res.costs["UKF-Dual"]))
    assert montecarlo.default_controllers(da.Scenario.for_problem(LAG)) == [
        "EKF-HCE",
        "EKF-Cautious",
        "EKF-Dual",
        "UKF-HCE",
        "UKF-Cautious",
        "UKF-Dual",
        "RLS-CE",
    ]
    with pytest.raises(
        ValueError, match="Known-model needs a plant with a known input-affine form"
    ):
        da.run_study(LAG, controllers=["UKF-Dual", "Known-model"], trials=2, jobs=1)


def test_dualadapt_problems_lists_them_with_sources():
    res = subprocess.run(
        [sys.executable, "-m", "dualadapt", "problems"],
        capture_output=True,
        text=True,
        env=ENV,
    )
    assert res.returncode == 0
    rows = [r for r in res.stdout.splitlines() if r.startswith("| ") and "---" not in r]
    names = [r.split("|")[1].strip() for r in rows[1:]]
    assert names == list(da.problems.PROBLEMS)
    for name, row in zip(names, rows[1:], strict=True):
        assert da.problems.PROBLEMS[name].source in row


def test_a_study_in_a_users_file_runs_from_the_cli(tmp_path):
    user = tmp_path / "my_study.py"
    user.write_text(
        textwrap.dedent("""
        import numpy as np
        import dualadapt as da

        def plant(dt):
            return da.affine_plant(lambda x: 0.5 * np.sin(x),
                                   lambda x: np.ones((*x.shape, 1)), s=1, dt=dt)

        def reference(n_samples, dt):
            return 0.5 * np.ones((1, n_samples))

        study = da.Problem(name="mine", plant=plant, reference=reference, s=1,
                           n=1, p=0, dt=0.02, n_steps=20, noise_var=0.001,
                           u_max=2.0, source="my file")
        controllers = ["UKF-Dual", "Known-model"]
    """)
    )
    out = tmp_path / "out"
    res = subprocess.run(
        [
            sys.executable,
            "-m",
            "dualadapt",
            "study",
            str(user),
            "--trials",
            "4",
            "--jobs",
            "2",
            "--out",
            str(out),
            "--quiet",
        ],
        capture_output=True,
        text=True,
        env=ENV,
        cwd=tmp_path,
    )
    assert res.returncode == 0, res.stderr
    for name in ["results.md", "summary.csv", "costs.csv", "config.json", "costs.png"]:
        assert (out / name).stat().st_size > 0, name
    assert "| Known-model |" in (out / "results.md").read_text()
    cfg = json.loads((out / "config.json").read_text())
    assert cfg["scenario"]["problem"]["name"] == "mine"


@pytest.mark.parametrize(
    "args,message",
    [
        (["study", "nope"], "unknown problem 'nope'; choose from paper"),
        (["study", "missing.py"], "no such file 'missing.py'"),
    ],
)
def test_study_errors_exit_2_with_one_line(args, message, tmp_path):
    res = subprocess.run(
        [sys.executable, "-m", "dualadapt", *args],
        capture_output=True,
        text=True,
        env=ENV,
        cwd=tmp_path,
    )
    assert res.returncode == 2 and message in res.stderr
    assert len(res.stderr.strip().splitlines()) == 1
