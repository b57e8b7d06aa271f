"""Equal-budget tuning (dualadapt.study.tuning) and per-row settings in studies."""

import json
import math
import sys

import numpy as np
import pytest

import dualadapt as da
from dualadapt.cli import main
from dualadapt.problems import PROBLEMS
from dualadapt.study import montecarlo, registry, tuning

#: Short runs: the integrator (one weight for the classical rows, fast) and
#: the paper's plant over 30 samples.
INTEGRATOR = da.Scenario.for_problem(PROBLEMS["integrator-unknown-gain"]).with_(
    n_steps=20
)
PAPER_SHORT = da.PAPER.with_(n_steps=30)
UNTUNED = {"scenario": {}, "controller": {}}


def _median(result, row):
    """The objective, computed here: a diverged trial's cost taken as inf."""
    cost = result.costs[row].copy()
    cost[result.diverged[row]] = np.inf
    return float(np.median(cost))


@pytest.fixture
def hand_rows():
    """Register rows for the test; remove them after it."""
    added = []

    def register(name, factory):
        registry.register_controller(name, factory, replace=True)
        added.append(name)

    yield register
    for name in added:
        registry._FACTORIES.pop(name, None)


# -- settings in run_study ---------------------------------------------------
def test_scenario_settings_give_the_costs_of_the_scenario_changed_by_hand():
    settings = {
        "UKF-Dual": {"scenario": {"q2": 0.05, "p0": 0.3}},
        "RLS-CE": {"scenario": {"q_delta": 0.01}, "controller": {}},
        "STR": {"controller": {"lam": 0.9}},  # not run: ignored
    }
    kw = {"trials": 4, "seed": 3, "jobs": 1}
    res = da.run_study(PAPER_SHORT, ["UKF-Dual", "RLS-CE"], settings=settings, **kw)
    dual = da.run_study(PAPER_SHORT.with_(q2=0.05, p0=0.3), ["UKF-Dual"], **kw)
    rls = da.run_study(PAPER_SHORT.with_(q_delta=0.01), ["RLS-CE"], **kw)
    plain = da.run_study(PAPER_SHORT, ["UKF-Dual", "RLS-CE"], **kw)
    np.testing.assert_array_equal(res.costs["UKF-Dual"], dual.costs["UKF-Dual"])
    np.testing.assert_array_equal(res.costs["RLS-CE"], rls.costs["RLS-CE"])
    for row in ("UKF-Dual", "RLS-CE"):  # the settings changed something
        assert not np.array_equal(res.costs[row], plain.costs[row])
    assert res.config["settings"] == {
        "UKF-Dual": {"scenario": {"q2": 0.05, "p0": 0.3}, "controller": {}},
        "RLS-CE": {"scenario": {"q_delta": 0.01}, "controller": {}},
    }


def test_controller_settings_give_the_costs_of_a_row_built_by_hand(hand_rows):
    # independent of the registry's factories: the constructors called here
    hand_rows(
        "STR-by-hand",
        lambda sc: da.STRController(sc.s, u_max=sc.u_max, dt=sc.dt, lam=0.97),
    )
    hand_rows(
        "MRAC-by-hand",
        lambda sc: da.MRACController(
            sc.s, offset=True, u_max=sc.u_max, dt=sc.dt, gamma=2.0, alpha=0.5
        ),
    )
    kw = {"trials": 5, "seed": 4, "jobs": 1}
    settings = {
        "STR": {"controller": {"lam": 0.97}},
        "MRAC": {"controller": {"gamma": 2.0, "alpha": 0.5}},
    }
    res = da.run_study(INTEGRATOR, ["STR", "MRAC"], settings=settings, **kw)
    hand = da.run_study(INTEGRATOR, ["STR-by-hand", "MRAC-by-hand"], **kw)
    plain = da.run_study(INTEGRATOR, ["STR", "MRAC"], **kw)
    for row in ("STR", "MRAC"):
        np.testing.assert_array_equal(res.costs[row], hand.costs[f"{row}-by-hand"])
        assert not np.array_equal(res.costs[row], plain.costs[row])


def test_no_settings_is_the_plain_study_to_the_bit(tmp_path):
    kw = {"trials": 3, "seed": 2, "jobs": 1}
    plain = da.run_study(INTEGRATOR, ["STR", "RLS-CE"], out=tmp_path / "a", **kw)
    # rows set to nothing, and rows the study does not run, change nothing
    settings = {"STR": UNTUNED, "UKF-Dual": {"scenario": {"q2": 0.1}}}
    same = da.run_study(
        INTEGRATOR, ["STR", "RLS-CE"], settings=settings, out=tmp_path / "b", **kw
    )
    assert "settings" not in plain.config and "settings" not in same.config
    assert plain.config["fingerprint"] == same.config["fingerprint"]
    for row in ("STR", "RLS-CE"):
        np.testing.assert_array_equal(plain.costs[row], same.costs[row])


def test_settings_are_recorded_and_checked_on_resume(tmp_path):
    kw = {"trials": 3, "seed": 2, "jobs": 1, "out": tmp_path}
    first = {"STR": {"controller": {"lam": 0.97}}}
    res = da.run_study(INTEGRATOR, ["STR"], settings=first, **kw)
    stored = json.loads((tmp_path / "config.json").read_text())
    assert stored["settings"] == {"STR": {"scenario": {}, "controller": {"lam": 0.97}}}
    again = da.run_study(INTEGRATOR, ["STR"], settings=first, resume=True, **kw)
    np.testing.assert_array_equal(res.costs["STR"], again.costs["STR"])
    other = {"STR": {"controller": {"lam": 0.9}}}
    with pytest.raises(montecarlo.ResumeMismatch, match=r"settings\.STR"):
        da.run_study(INTEGRATOR, ["STR"], settings=other, resume=True, **kw)


@pytest.mark.parametrize("key", tuning.FORBIDDEN_FIELDS)
def test_a_setting_of_the_problem_or_the_row_is_refused(key):
    value = PAPER_SHORT.to_dict()[key]
    with pytest.raises(ValueError, match=rf"run_study must not set '{key}' in row"):
        da.run_study(
            PAPER_SHORT,
            ["UKF-Dual"],
            trials=1,
            jobs=1,
            settings={"UKF-Dual": {"scenario": {key: value}}},
        )


@pytest.mark.parametrize(
    "settings, kind, message",
    [
        ({"UKF-Duel": {}}, ValueError, r"Got 'UKF-Duel' .* Did you mean 'UKF-Dual'"),
        (
            {"UKF-Dual": {"scenaro": {}}},
            ValueError,
            r"only the keys 'scenario' and 'controller' in row 'UKF-Dual'. "
            r"Got 'scenaro' instead. Did you mean 'scenario'",
        ),
        (
            {"UKF-Dual": {"scenario": {"q22": 0.1}}},
            ValueError,
            r"only Scenario fields in the 'scenario' of row 'UKF-Dual'. Got 'q22'",
        ),
        (
            {"UKF-Dual": {"controller": {"eta": 0.1}}},
            ValueError,
            r"'controller' of row 'UKF-Dual' only .* \(none\). Got 'eta'",
        ),
        (
            {"STR": {"controller": {"lamb": 0.9}}},
            ValueError,
            r"'controller' of row 'STR' .* Got 'lamb' .* Did you mean 'lam'",
        ),
        ({"STR": {"scenario": [1]}}, TypeError, r"'scenario' of row 'STR'"),
        ({"STR": 0.9}, TypeError, r"map row 'STR'"),
        (["STR"], TypeError, r"'settings' parameter of run_study must be a mapping"),
    ],
)
def test_bad_settings_are_refused_naming_the_row_and_key(settings, kind, message):
    with pytest.raises(kind, match=message):
        da.run_study(INTEGRATOR, ["STR"], trials=1, jobs=1, settings=settings)


def test_a_bad_value_is_refused_before_any_trial(tmp_path):
    with pytest.raises(ValueError, match="lam"):
        da.run_study(
            INTEGRATOR,
            ["STR"],
            trials=1,
            jobs=1,
            out=tmp_path,
            settings={"STR": {"controller": {"lam": -1.0}}},
        )
    assert not (tmp_path / "costs.csv").exists()


# -- the settings file -------------------------------------------------------
def test_the_settings_file_round_trips_and_runs_as_the_dict(tmp_path):
    rows = {
        "UKF-Dual": {"scenario": {"q2": np.float64(0.05)}},
        "STR": {"controller": {"lam": 0.97}},
    }
    path = da.write_settings(
        tmp_path / "s" / "settings.json",
        rows,
        problem=INTEGRATOR,
        tuning={"budget": 3, "best": None},
    )
    doc = json.loads(path.read_text())
    assert (doc["format"], doc["version"]) == ("dualadapt-settings", 1)
    assert doc["problem"] == "integrator-unknown-gain"
    assert doc["tuning"] == {"budget": 3, "best": None}
    read = da.read_settings(path, problem=INTEGRATOR.problem)
    assert read == {
        "UKF-Dual": {"scenario": {"q2": 0.05}, "controller": {}},
        "STR": {"scenario": {}, "controller": {"lam": 0.97}},
    }
    kw = {"trials": 3, "seed": 1, "jobs": 1}
    by_path = da.run_study(INTEGRATOR, ["STR"], settings=path, **kw)
    by_dict = da.run_study(INTEGRATOR, ["STR"], settings=rows, **kw)
    np.testing.assert_array_equal(by_path.costs["STR"], by_dict.costs["STR"])
    with pytest.raises(ValueError, match="chosen on the problem 'integrator"):
        da.run_study(PAPER_SHORT, ["STR"], settings=path, **kw)


def test_a_file_that_is_not_a_settings_file_is_refused(tmp_path):
    path = tmp_path / "x.json"
    path.write_text(json.dumps({"format": "other"}))
    with pytest.raises(ValueError, match="must be 'dualadapt-settings'"):
        da.read_settings(path)
    path.write_text(json.dumps({"format": "dualadapt-settings", "version": 2}))
    with pytest.raises(ValueError, match="version 2"):
        da.read_settings(path)
    path.write_text("{")
    with pytest.raises(ValueError, match="not JSON"):
        da.read_settings(path)
    doc = {
        "format": "dualadapt-settings",
        "version": 1,
        "problem": "paper",
        "rows": {"UKF-Dual": {"scenario": {"dt": 0.01}}},
    }
    path.write_text(json.dumps(doc))
    with pytest.raises(ValueError, match=r"x\.json\) must not set 'dt' in row"):
        da.read_settings(path)
    with pytest.raises(ValueError, match="must not set 'n_steps'"):
        da.write_settings(path, {"STR": {"scenario": {"n_steps": 3}}}, problem="p")


# -- tune --------------------------------------------------------------------
def test_the_search_spaces():
    assert set(tuning.SEARCH_SPACES) == set(registry.controller_names())
    idc = {"q2", "p0", "q_rho", "z0_bound", "q_delta", "gain_prior"}
    for row, space in tuning.SEARCH_SPACES.items():
        names = {t.name for t in space}
        if row.startswith(("UKF-", "EKF-", "SRUKF-")):
            assert names == idc and {t.target for t in space} == {"scenario"}
        elif row == "RLS-CE":
            assert names == {"q2", "q_delta", "P0", "Q_theta"}
            for t in space:  # the controller part: the row's RLS_PRESET, in range
                assert t.target == "scenario" or t.low <= t.default <= t.high
        elif row in ("MRAC", "STR", "MFAC", "NN-GD-CE", "GPC"):
            assert names and {t.target for t in space} == {"controller"}
            for t in space:  # the constructors' defaults are in range
                assert t.low <= t.default <= t.high, (row, t)
        else:
            assert row == "Known-model" or row.startswith("Gain-")
            assert space == ()
    for t in tuning.SEARCH_SPACES["UKF-Dual"]:  # and the paper's
        value = getattr(da.PAPER, t.name)
        assert t.low <= value <= t.high or (t.zero and value == 0)


def test_a_row_that_looks_ahead_tunes_its_horizon_from_one_to_its_default():
    lookahead = INTEGRATOR.with_(horizon=3)
    ukf = tuning.search_space("UKF-Dual", lookahead)
    assert ukf[:-1] == tuning.SEARCH_SPACES["UKF-Dual"]
    horizon = ukf[-1]
    assert (horizon.name, horizon.low, horizon.high) == ("horizon", 1, 3)
    assert horizon.integer and horizon.target == "scenario"
    # one-step rows, and every row where the scenario looks one step ahead
    assert tuning.search_space("RLS-CE", lookahead) == tuning.SEARCH_SPACES["RLS-CE"]
    assert (
        tuning.search_space("UKF-Dual", INTEGRATOR) == tuning.SEARCH_SPACES["UKF-Dual"]
    )
    # a predictive row without a scenario horizon: the problem's
    vdp = da.Scenario.for_problem(PROBLEMS["van-der-pol"], fit=False)
    assert da.study.problem_horizon(vdp.problem, vdp.dt) == 2
    assert [t.name for t in tuning.search_space("EKF-Dual", vdp)][-1] != "horizon"
    # at H = 2 the probing law is the one at H = 1: nothing to tune
    assert (
        tuning.search_space("EKF-Predictive", vdp)
        == tuning.SEARCH_SPACES["EKF-Predictive"]
    )
    assert (
        tuning.search_space("UKF-Probing", INTEGRATOR.with_(horizon=2))
        == (tuning.SEARCH_SPACES["UKF-Probing"])
    )
    assert tuning.search_space("UKF-Probing", lookahead)[-1].high == 3
    pplus = da.Scenario.for_problem(PROBLEMS["quadruple-tank-non-min-phase"], fit=False)
    drawn = tuning.search_space("EKF-Predictive", pplus)[-1]
    expected = da.study.problem_horizon(pplus.problem, pplus.dt)
    assert (drawn.low, drawn.high, drawn.default) == (2, expected, expected)
    assert expected > 2  # and H = 1, another model there, is not drawn


def test_search_space_refuses_an_unknown_row_and_a_non_scenario():
    with pytest.raises(
        ValueError, match="'row' parameter of search_space must be among"
    ):
        tuning.search_space("UKF-Dul", INTEGRATOR)
    with pytest.raises(
        TypeError, match="'scenario' parameter of search_space must be a Scen"
    ):
        tuning.search_space("UKF-Dual", PROBLEMS["van-der-pol"])


def test_tune_draws_the_horizon_and_runs_each_setting_as_run_study_does():
    res = da.tune(INTEGRATOR.with_(horizon=3), ["EKF-Dual"], budget=4, trials=2, jobs=1)
    history = res.history["EKF-Dual"]
    assert history[0]["setting"] == UNTUNED  # the default: H = 3
    drawn = [h["setting"]["scenario"]["horizon"] for h in history[1:]]
    assert all(isinstance(h, int) and 1 <= h <= 3 for h in drawn)
    last = history[-1]
    plain = da.run_study(
        INTEGRATOR.with_(horizon=3),
        ["EKF-Dual"],
        2,
        da.study.TUNING_SEED,
        settings={"EKF-Dual": last["setting"]},
        chunk=res.config["chunk"]["EKF-Dual"],
    )
    assert last["median"] == _median(plain, "EKF-Dual")


def test_the_training_seed_is_none_of_the_reported_or_earlier_ones():
    assert da.study.TUNING_SEED not in (0, 1, 1000)
    first = [montecarlo.trial_seed(s, 0).generate_state(4) for s in (0, 1, 1000)]
    mine = montecarlo.trial_seed(da.study.TUNING_SEED, 0).generate_state(4)
    assert not any(np.array_equal(mine, other) for other in first)


def test_tune_starts_at_the_default_and_reports_a_median_run_study_finds():
    # finalists=0: the lowest training median chooses
    res = da.tune(
        INTEGRATOR, ["STR", "RLS-CE"], budget=5, trials=6, jobs=1, finalists=0
    )
    assert res.config["seed"] == da.study.TUNING_SEED
    improved = False
    for row in ("STR", "RLS-CE"):
        history = res.history[row]
        assert len(history) == 5 and history[0]["setting"] == UNTUNED
        # the default's median, by run_study on the training seed
        chunk = res.config["chunk"][row]
        plain = da.run_study(INTEGRATOR, [row], 6, da.study.TUNING_SEED, chunk=chunk)
        assert res.default[row] == _median(plain, row)
        assert res.best[row] <= res.default[row]
        assert res.best[row] == min(h["median"] for h in history)
        # the best setting's median, recomputed with run_study
        tuned = da.run_study(
            INTEGRATOR,
            [row],
            6,
            da.study.TUNING_SEED,
            chunk=chunk,
            jobs=1,
            settings={row: res.settings[row]},
        )
        assert res.best[row] == _median(tuned, row)
        improved |= res.settings[row] != UNTUNED
    assert improved  # else the recomputation above checks the default only
    assert res.finalists == {"STR": [], "RLS-CE": []}
    # repeatable: the same settings and medians again
    again = da.tune(
        INTEGRATOR, ["STR", "RLS-CE"], budget=5, trials=6, jobs=1, finalists=0
    )
    assert again.history["STR"] == [
        {**h, "seconds": g["seconds"]}
        for h, g in zip(res.history["STR"], again.history["STR"], strict=True)
    ]


def test_a_diverged_trial_scores_inf_even_with_a_finite_cost(tmp_path):
    # y_bound = 1: one of six training trials runs away, its cost finite
    sc = INTEGRATOR.with_(y_bound=1.0)
    res = da.tune(sc, ["STR"], budget=1, trials=6, jobs=1)
    plain = da.run_study(sc, ["STR"], 6, da.study.TUNING_SEED, jobs=1, chunk=6)
    assert plain.diverged["STR"].sum() == 1 and np.isfinite(plain.costs["STR"]).all()
    assert res.default["STR"] == _median(plain, "STR")
    kept = plain.costs["STR"][~plain.diverged["STR"]]  # as the tables count
    assert res.default["STR"] > float(np.median(kept)) == plain.summary[0]["median"]
    # every trial runs away: every setting scores inf, the default is kept
    res = da.tune(INTEGRATOR.with_(y_bound=0.5), ["STR"], 3, 4, jobs=1, out=tmp_path)
    assert math.isinf(res.best["STR"]) and res.settings["STR"] == UNTUNED
    doc = json.loads((tmp_path / "settings.json").read_text())
    assert doc["tuning"]["rows"]["STR"]["best_median"] is None  # inf in JSON


def test_the_first_evaluation_is_the_enqueued_default(tmp_path):
    import inspect

    import optuna

    da.tune(INTEGRATOR, ["STR", "RLS-CE"], budget=2, trials=3, jobs=1, out=tmp_path)
    params = inspect.signature(da.STRController).parameters
    lam, n_a = params["lam"].default, params["n_a"].default
    expected = {
        "STR": {"lam": lam, "n_a": n_a},
        "RLS-CE": {
            "q2": INTEGRATOR.q2,
            "use_q_delta": INTEGRATOR.q_delta != 0,
            "P0": 1.0,
            "Q_theta": 1e-2,
        },
    }
    backend = tuning._import_optuna()[1]
    for row, params in expected.items():
        path = tmp_path / "journals" / f"{row}.journal"
        storage = optuna.storages.JournalStorage(backend(str(path)))
        first = optuna.load_study(study_name=row, storage=storage).trials[0]
        assert first.user_attrs["default"] and first.user_attrs["setting"] == UNTUNED
        assert first.params == params


def test_resume_reuses_the_evaluations_done_and_completes_the_budget(tmp_path):
    rows = ["RLS-CE", "STR"]
    calls = []

    def interrupt(done, total):
        calls.append((done, total))
        if done == 3:  # RLS-CE done, one evaluation of STR
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        da.tune(
            INTEGRATOR,
            rows,
            2,
            3,
            jobs=1,
            out=tmp_path,
            progress=interrupt,
            finalists=0,
        )
    doc = json.loads((tmp_path / "settings.json").read_text())
    assert list(doc["rows"]) == ["RLS-CE"]  # written when its row finished
    with pytest.raises(FileExistsError, match="resume"):
        da.tune(INTEGRATOR, rows, 2, 3, jobs=1, out=tmp_path)

    calls.clear()
    kw = {"jobs": 1, "out": tmp_path, "resume": True, "finalists": 0}
    two = da.tune(INTEGRATOR, rows, 2, 3, progress=lambda *a: calls.append(a), **kw)
    assert calls == [(3, 4), (4, 4)]  # one evaluation left, none rerun

    calls.clear()
    four = da.tune(INTEGRATOR, rows, 4, 3, progress=lambda *a: calls.append(a), **kw)
    assert calls == [(4, 8), (5, 8), (6, 8), (7, 8), (8, 8)]
    for row in rows:
        assert len(four.history[row]) == 4
        assert four.history[row][:2] == two.history[row]  # reused as stored
    # as if never interrupted: the same settings asked, the same medians
    straight = da.tune(
        INTEGRATOR, rows, 4, 3, jobs=1, out=tmp_path / "straight", finalists=0
    )
    for row in rows:
        assert [(h["setting"], h["median"]) for h in four.history[row]] == [
            (h["setting"], h["median"]) for h in straight.history[row]
        ]
    doc = json.loads((tmp_path / "settings.json").read_text())
    assert doc["tuning"]["rows"]["STR"]["evaluations"] == 4
    assert da.read_settings(tmp_path / "settings.json") == four.settings
    # a journal of another configuration is refused
    with pytest.raises(montecarlo.ResumeMismatch, match=r"trials \(3 there, 4 now\)"):
        da.tune(INTEGRATOR, rows, 4, 4, **kw)


def _fresh_and_training_medians(row, setting, trials, fresh):
    """Training and fresh medians of ``setting`` from one run_study of
    ``trials + fresh`` trials, in ``trials``-trial chunks as tune runs them."""
    plain = da.run_study(
        INTEGRATOR,
        [row],
        trials + fresh,
        da.study.TUNING_SEED,
        jobs=1,
        chunk=trials,
        settings={row: setting},
    )
    cost = plain.costs[row].copy()
    cost[plain.diverged[row]] = np.inf
    return float(np.median(cost[:trials])), float(np.median(cost[trials:]))


def test_finalists_run_on_fresh_trials_and_choose_the_setting(tmp_path):
    res = da.tune(INTEGRATOR, ["STR"], budget=6, trials=6, jobs=1, out=tmp_path)
    history = res.history["STR"]
    # the default, then the two other evaluations with the lowest training medians
    ranked = sorted(history[1:], key=lambda h: h["median"])
    finals = res.finalists["STR"]
    assert [f["evaluation"] for f in finals] == [0] + [
        h["evaluation"] for h in ranked[:2]
    ]
    assert res.config["chunk"]["STR"] == 6  # so the batches below are tune's
    for f in finals:
        setting = history[f["evaluation"]]["setting"]
        # fresh: trials 6 .. 17 (2 * trials) of the training seed
        training, fresh = _fresh_and_training_medians("STR", setting, 6, 12)
        assert f["median"] == training and f["fresh_median"] == fresh
    pick = min(finals, key=lambda f: f["fresh_median"])
    assert res.chosen["STR"] == pick["evaluation"]
    assert res.settings["STR"] == history[pick["evaluation"]]["setting"]
    assert res.best["STR"] == pick["median"]
    # recorded in the settings file, and not rerun on resume
    doc = json.loads((tmp_path / "settings.json").read_text())
    row = doc["tuning"]["rows"]["STR"]
    assert doc["tuning"]["finalists"] == 2 and doc["tuning"]["finalist_trials"] == 12
    assert row["best_evaluation"] == pick["evaluation"]
    assert [f["fresh_median"] for f in row["finalists"]] == [
        f["fresh_median"] for f in finals
    ]
    calls = []
    kw = {"jobs": 1, "out": tmp_path, "resume": True}
    kw["progress"] = lambda *a: calls.append(a)
    again = da.tune(INTEGRATOR, ["STR"], budget=6, trials=6, **kw)
    assert calls == [(9, 9)] and again.finalists == res.finalists
    # other fresh trials are other runs: three more evaluations
    calls.clear()
    four = da.tune(INTEGRATOR, ["STR"], budget=6, trials=6, finalist_trials=4, **kw)
    assert calls == [(6, 9), (7, 9), (8, 9), (9, 9)]
    assert (
        four.finalists["STR"][0]["fresh_median"]
        == _fresh_and_training_medians("STR", UNTUNED, 6, 4)[1]
    )


def test_the_finalists_are_the_default_and_the_best_distinct_finite_draws():
    def h(evaluation, median, setting):
        return {"evaluation": evaluation, "median": median, "setting": setting}

    a, b, c = ({"scenario": {"q2": q}, "controller": {}} for q in (0.1, 0.2, 0.3))
    history = [
        h(0, 5.0, UNTUNED),
        h(1, math.inf, a),  # scores inf: no finalist
        h(2, 3.0, b),
        h(3, 3.0, b),  # the same setting as evaluation 2
        h(4, 4.0, c),
        h(5, 3.0, a),  # ties evaluation 2 on training: after it
    ]
    picks = lambda k: [p["evaluation"] for p in tuning._finalists(history, k)]  # noqa: E731
    assert picks(1) == [0, 2]
    assert picks(2) == [0, 2, 5]
    assert picks(9) == [0, 2, 5, 4]  # all there are
    assert (
        picks(0) == [] and tuning._finalists(history[:2], 2) == []
    )  # the default alone


def test_resume_counts_a_row_without_finalists_once(tmp_path):
    # every trial runs away: every draw scores inf, the default is kept
    sc = INTEGRATOR.with_(y_bound=0.5)
    calls = []
    kw = {"jobs": 1, "out": tmp_path, "progress": lambda *a: calls.append(a)}
    res = da.tune(sc, ["STR"], 3, 4, **kw)
    assert res.finalists == {"STR": []} and calls[-1] == (6, 6)
    calls.clear()
    da.tune(sc, ["STR"], 3, 4, resume=True, **kw)
    assert calls == [(3, 6), (6, 6)]
    doc = json.loads((tmp_path / "settings.json").read_text())
    assert doc["tuning"]["rows"]["STR"]["finalists"] == []


def test_the_default_alone_needs_no_fresh_trials():
    calls = []
    res = da.tune(
        INTEGRATOR,
        ["STR"],
        budget=1,
        trials=4,
        jobs=1,
        progress=lambda *a: calls.append(a),
    )
    assert res.finalists == {"STR": []} and res.chosen == {"STR": 0}
    assert res.settings["STR"] == UNTUNED and calls[-1] == (1, 1)


def test_jobs_split_the_training_trials():
    res = da.tune(INTEGRATOR, ["STR"], budget=1, trials=5, jobs=2)
    assert res.config["chunk"] == {"STR": 3}
    plain = da.run_study(INTEGRATOR, ["STR"], 5, da.study.TUNING_SEED, chunk=3)
    assert res.default["STR"] == _median(plain, "STR")


def test_a_custom_space():
    space = {"STR": [da.study.Tunable("lam", 0.98, 0.99, target="controller")]}
    res = da.tune(INTEGRATOR, ["STR"], budget=3, trials=2, jobs=1, space=space)
    for h in res.history["STR"][1:]:
        assert 0.98 <= h["setting"]["controller"]["lam"] <= 0.99


@pytest.mark.parametrize(
    "args, kwargs, kind, message",
    [
        ((["STR"], 0), {}, ValueError, r"'budget' parameter of tune .* >= 1"),
        ((["STR"], 2.0), {}, TypeError, r"'budget' parameter of tune"),
        ((["STR"], 2, 0), {}, ValueError, r"'trials' parameter of tune"),
        ((["STR"], 2), {"seed": -1}, ValueError, r"'seed' parameter of tune"),
        ((["Known-model"], 2), {}, ValueError, r"\['Known-model'\] have none"),
        ((["STRR"], 2), {}, ValueError, r"Did you mean 'STR'"),
        (("STR", 2), {}, TypeError, r"not a str"),
        ((["STR", "STR"], 2), {}, ValueError, r"each row once"),
        ((["STR"], 2), {"resume": True}, ValueError, r"'resume' .* come with out"),
        ((["STR"], 2), {"finalists": -1}, ValueError, r"'finalists' .* >= 0"),
        ((["STR"], 2), {"finalists": True}, ValueError, r"'finalists' .* integer"),
        ((["STR"], 2), {"finalist_trials": 0}, ValueError, r"'finalist_trials'"),
        (
            (["STR"], 2),
            {"space": {"STR": [da.study.Tunable("n_steps", 5, 10)]}},
            ValueError,
            r"must not set 'n_steps' in row 'STR'",
        ),
        (
            (["STR"], 2),
            {"space": {"STR": [da.study.Tunable("lamb", 0.9, 1, target="controller")]}},
            ValueError,
            r"Did you mean 'lam'",
        ),
        (
            (["STR"], 2),
            {"space": {"UKF-Dual": []}},
            ValueError,
            r"'space' parameter of tune must name rows among \['STR'\]",
        ),
    ],
)
def test_tune_refuses_bad_arguments(args, kwargs, kind, message):
    with pytest.raises(kind, match=message):
        da.tune(INTEGRATOR, *args, jobs=1, **kwargs)


def test_a_bad_tunable_is_refused():
    with pytest.raises(ValueError, match=r"'low' parameter of Tunable must be > 0"):
        da.study.Tunable("q2", 0.0, 1.0, log=True)
    with pytest.raises(ValueError, match=r"'high' parameter of Tunable"):
        da.study.Tunable("q2", 1.0, 1.0)
    with pytest.raises(ValueError, match=r"'target' parameter of Tunable"):
        da.study.Tunable("q2", 0.1, 1.0, target="law")


# -- the command -------------------------------------------------------------
def test_the_tune_command_writes_settings_that_study_reads(tmp_path, capsys):
    out = tmp_path / "tuning"
    common = ["integrator-unknown-gain", "--controllers", "STR,RLS-CE", "--jobs", "1"]
    argv = ["tune", *common, "--budget", "2", "--trials", "3", "--out", str(out)]
    argv += ["--finalists", "1", "--finalist-trials", "2"]
    assert main([*argv, "--quiet"]) == 0
    text = capsys.readouterr().out
    assert "| STR |" in text and "| RLS-CE |" in text and "settings.json" in text
    assert "finalists on 2 fresh trials" in text
    settings = da.read_settings(out / "settings.json")
    assert set(settings) == {"STR", "RLS-CE"}
    tuning_doc = json.loads((out / "settings.json").read_text())["tuning"]
    assert (tuning_doc["finalists"], tuning_doc["finalist_trials"]) == (1, 2)
    assert len(tuning_doc["rows"]["STR"]["finalists"]) == 2  # the default and one
    with pytest.raises(SystemExit) as exc:  # the journals are there
        main([*argv, "--quiet"])
    assert exc.value.code == 2
    assert "--resume" in capsys.readouterr().err
    assert main([*argv, "--quiet", "--resume"]) == 0
    capsys.readouterr()

    study_out = tmp_path / "study"
    argv = ["study", *common, "--trials", "2", "--out", str(study_out), "--quiet"]
    assert main([*argv, "--settings", str(out / "settings.json")]) == 0
    config = json.loads((study_out / "config.json").read_text())
    tuned = {r: s for r, s in settings.items() if s != UNTUNED}
    assert config.get("settings", {}) == tuned
    with pytest.raises(SystemExit) as exc:
        main([*argv, "--settings", str(tmp_path / "missing.json")])
    assert exc.value.code == 2
    assert "argument --settings" in capsys.readouterr().err


def test_the_tune_command_refuses_a_row_with_nothing_to_tune(tmp_path, capsys):
    argv = ["tune", "integrator-unknown-gain", "--controllers", "Known-model"]
    with pytest.raises(SystemExit) as exc:
        main([*argv, "--out", str(tmp_path), "--quiet"])
    assert exc.value.code == 2
    assert "Known-model has nothing to tune" in capsys.readouterr().err


def test_the_tune_command_documents_itself(capsys):
    with pytest.raises(SystemExit):
        main(["tune", "--help"])
    text = capsys.readouterr().out
    for option in ("--budget", "--trials", "--seed", "--resume", "--controllers"):
        assert option in text
    assert "2024" in text and "dualadapt[tune]" in text


def test_without_optuna_tune_says_how_to_install_it(monkeypatch):
    monkeypatch.setitem(sys.modules, "optuna", None)  # import optuna fails
    with pytest.raises(ImportError, match=r'pip install "dualadapt\[tune\]"'):
        da.tune(INTEGRATOR, ["STR"], budget=1, trials=1, jobs=1)


def test_tpe_models_from_the_fifth_evaluation():
    """Evaluations 2-4 are the random start-up draws, from the fifth TPE's.

    Optuna's own RandomSampler, seeded as ``tune`` seeds each evaluation,
    gives the start-up draws; the fifth evaluation is not that draw.
    """
    optuna = pytest.importorskip("optuna")
    res = da.tune(INTEGRATOR, ["STR"], budget=6, trials=2, jobs=1)
    lams = [h["setting"]["controller"].get("lam") for h in res.history["STR"]]
    assert lams[0] is None  # the default

    def random_lam(evaluation):
        seed = tuning._sampler_seed(tuning.TUNING_SEED, "STR", evaluation)
        study = optuna.create_study(sampler=optuna.samplers.RandomSampler(seed))
        lam = tuning.SEARCH_SPACES["STR"][0]  # STR's space: lam first
        return study.ask().suggest_float(lam.name, lam.low, lam.high)

    for evaluation in (1, 2, 3):
        assert lams[evaluation] == random_lam(evaluation)
    assert lams[4] != random_lam(4)


def test_a_journal_of_the_old_sampler_is_refused(tmp_path, monkeypatch):
    """A journal written with Optuna's 10 start-up trials does not resume."""
    pytest.importorskip("optuna")
    old = {"name": "TPESampler", "n_startup_trials": 10}
    monkeypatch.setattr(tuning, "_SAMPLER", old)
    da.tune(INTEGRATOR, ["STR"], budget=1, trials=2, jobs=1, out=tmp_path)
    monkeypatch.undo()
    with pytest.raises(
        montecarlo.ResumeMismatch,
        match=r"sampler\.n_startup_trials \(10 there, 4 now\)",
    ):
        da.tune(
            INTEGRATOR, ["STR"], budget=2, trials=2, jobs=1, out=tmp_path, resume=True
        )
