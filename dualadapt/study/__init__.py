"""The study layer: scenarios, simulation, Monte Carlo, statistics, registry.

- :mod:`.scenario`: the experiment as data; :data:`PAPER` and the paper's Table I.
- :mod:`.simulate`: native closed-loop runs of one or many trials.
- :mod:`.registry`: controllers by name, built for a scenario.
- :mod:`.montecarlo`: seeds, units of work, the run and its result.
- :mod:`.executors`: this process, a process pool or a Dask cluster.
- :mod:`.checkpoints`: the finished units of a run, for ``resume``.
- :mod:`.datafiles`: the study's data, ``costs.csv`` and ``config.json``.
- :mod:`.statistics`: summaries and paired comparisons.
- :mod:`.gain_check`: before a study, does u_k show in y_{k+1} above the noise.
- :mod:`.defaults`: the settings that fit a problem (signal scales, horizon, model).
- :mod:`.horizon`: the predictive law's horizon from the plant's held-step response.
- :mod:`.tuning`: equal-budget tuning of the rows (Optuna) and the settings file.
"""

from .defaults import (
    predictive_regressor,
    problem_defaults,
    problem_horizon,
    problem_scales,
    step_nonlinearity,
)
from .gain_check import OneStepGainReport, check_one_step_gain
from .horizon import DEFAULT_MAX_HORIZON, held_step_response, horizon_for_problem
from .montecarlo import (
    StudyResult,
    Table1Result,
    run_study,
    run_table1,
    run_unit,
    trial_seed,
)
from .problem import Problem, default_y_bound
from .registry import (
    ALL_CONTROLLERS,
    CONTROLLERS,
    build_controller,
    controller_applies,
    controller_names,
    register_controller,
)
from .scenario import PAPER, PAPER_TABLE1, Scenario
from .simulate import (
    FIGURE2_MODES,
    Trial,
    closed_loop,
    draw_trial_inputs,
    figure2_trials,
    plant_stream,
    run_closed_loop,
    scenario_inputs,
    simulate,
    tracking_cost,
    trial_noise,
    trial_streams,
)
from .statistics import paired_comparison, summarise
from .tuning import (
    FINALISTS,
    FORBIDDEN_FIELDS,
    SEARCH_SPACES,
    TUNING_SEED,
    Tunable,
    TuningResult,
    check_settings,
    read_settings,
    search_space,
    tune,
    write_settings,
)

__all__ = [
    "ALL_CONTROLLERS",
    "CONTROLLERS",
    "FIGURE2_MODES",
    "PAPER",
    "PAPER_TABLE1",
    "FORBIDDEN_FIELDS",
    "SEARCH_SPACES",
    "FINALISTS",
    "TUNING_SEED",
    "Tunable",
    "TuningResult",
    "OneStepGainReport",
    "Problem",
    "StudyResult",
    "run_study",
    "Scenario",
    "Table1Result",
    "Trial",
    "build_controller",
    "check_one_step_gain",
    "check_settings",
    "closed_loop",
    "DEFAULT_MAX_HORIZON",
    "held_step_response",
    "horizon_for_problem",
    "predictive_regressor",
    "problem_defaults",
    "problem_horizon",
    "problem_scales",
    "step_nonlinearity",
    "controller_applies",
    "controller_names",
    "default_y_bound",
    "draw_trial_inputs",
    "figure2_trials",
    "paired_comparison",
    "read_settings",
    "plant_stream",
    "register_controller",
    "run_closed_loop",
    "run_table1",
    "run_unit",
    "scenario_inputs",
    "search_space",
    "simulate",
    "summarise",
    "tracking_cost",
    "trial_noise",
    "trial_seed",
    "trial_streams",
    "tune",
    "write_settings",
]
