"""dualadapt: unscented-transform dual adaptive neuro-control of MIMO systems.

A python-control / filterpy extension implementing "Unscented
Transform-based Dual Adaptive Control of Nonlinear MIMO Systems": two
sigmoid MLPs estimate f and G of y_k = f(x_{k-1}) + G(x_{k-1}) u_{k-1} + e_k,
a predictive UKF tracks their weights, and the Innovations Dual Control law
of Theorem 1 computes u_k.
"""

from .affine import RegressorLayout, affine_output
from .baselines import (
    KnownModelController,
    KnownModelState,
    RLSCEController,
    RLSFilter,
)
from .controller import Diagnostics, DualIDCController, IDCCore, IDCState, StepResult
from .estimators import (
    PredictiveEKF,
    PredictiveUKF,
    UTWeights,
    ekf_correct,
    measurement_jacobian,
    predictive_update,
    repair_covariance,
    robust_sigma_factor,
    sigma_factor,
    sigma_points,
    ut_correct,
)
from .idc import (
    MODES,
    idc_solve,
    linearised_control_law,
    linearised_law_terms,
    q3_for_mode,
    ut_control_law,
    ut_law_terms,
)
from .networks import NetworkLayout
from .plants import AffinePlant, affine_plant, paper_f, paper_G, paper_plant
from .plotting import (
    figure2_trials,
    plot_controls,
    plot_cost_distribution,
    plot_figure2,
    plot_uncertainty,
)
from .scenarios import PAPER, Scenario
from .signals import filtered_square_wave, paper_reference
from .simulate import (
    Trial,
    closed_loop,
    draw_trial_inputs,
    run_closed_loop,
    scenario_inputs,
    simulate,
    tracking_cost,
)

__version__ = "0.1.0"

__all__ = [
    "MODES",
    "PAPER",
    "Scenario",
    "Trial",
    "closed_loop",
    "ekf_correct",
    "linearised_control_law",
    "linearised_law_terms",
    "measurement_jacobian",
    "predictive_update",
    "repair_covariance",
    "robust_sigma_factor",
    "sigma_factor",
    "draw_trial_inputs",
    "run_closed_loop",
    "scenario_inputs",
    "simulate",
    "tracking_cost",
    "AffinePlant",
    "Diagnostics",
    "DualIDCController",
    "IDCState",
    "KnownModelController",
    "KnownModelState",
    "RLSCEController",
    "RLSFilter",
    "IDCCore",
    "NetworkLayout",
    "PredictiveEKF",
    "PredictiveUKF",
    "RegressorLayout",
    "StepResult",
    "UTWeights",
    "affine_output",
    "affine_plant",
    "figure2_trials",
    "filtered_square_wave",
    "idc_solve",
    "paper_G",
    "paper_f",
    "paper_plant",
    "paper_reference",
    "plot_controls",
    "plot_cost_distribution",
    "plot_figure2",
    "plot_uncertainty",
    "q3_for_mode",
    "sigma_points",
    "ut_control_law",
    "ut_correct",
    "ut_law_terms",
]
