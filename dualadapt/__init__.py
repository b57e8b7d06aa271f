"""dualadapt: unscented-transform dual adaptive neuro-control of MIMO systems.

A python-control / filterpy extension implementing "Unscented
Transform-based Dual Adaptive Control of Nonlinear MIMO Systems": two
sigmoid MLPs estimate f and G of y_k = f(x_{k-1}) + G(x_{k-1}) u_{k-1} + e_k,
a predictive UKF tracks their weights, and the Innovations Dual Control law
of Theorem 1 computes u_k.

The package is layered, lower layers never importing higher ones:
:mod:`~dualadapt.model` (plants, networks, signals),
:mod:`~dualadapt.estimation` (filters), :mod:`~dualadapt.control` (laws,
policies, controllers), :mod:`~dualadapt.study` (scenarios, simulation,
Monte Carlo), :mod:`~dualadapt.report` (plots, tables) and the
``dualadapt`` command. The names below are the public API, loaded on
first use (SPEC 1 lazy loading): ``import dualadapt`` imports neither
python-control nor matplotlib; python-control loads matplotlib itself
(``control.freqplot``) once a control-based name is used.
"""

import importlib

from ._version import __version__

#: Public name -> the subpackage that defines it.
_PUBLIC = {
    # model
    "affine_output": "model",
    "affine_plant": "model",
    "AffinePlant": "model",
    "BasisApproximator": "model",
    "SumApproximator": "model",
    "ScaledApproximator": "model",
    "SignalScales": "model",
    "linear_residual_approximator": "model",
    "rbf_approximator": "model",
    "IntegrationError": "model",
    "SampledSystem": "model",
    "sampled_system": "model",
    "filtered_square_wave": "model",
    "NetworkLayout": "model",
    "paper_f": "model",
    "paper_G": "model",
    "paper_plant": "model",
    "paper_reference": "model",
    "RegressorLayout": "model",
    # estimation
    "ekf_correct": "estimation",
    "measurement_jacobian": "estimation",
    "predictive_update": "estimation",
    "PredictiveEKF": "estimation",
    "PredictiveUKF": "estimation",
    "repair_covariance": "estimation",
    "RLSFilter": "estimation",
    "robust_sigma_factor": "estimation",
    "sigma_factor": "estimation",
    "sigma_points": "estimation",
    "ut_correct": "estimation",
    "UTWeights": "estimation",
    # control
    "Diagnostics": "control",
    "DualIDCController": "control",
    "idc_solve": "control",
    "IDCCore": "control",
    "IDCState": "control",
    "IntegratorGainController": "control",
    "SquareRootIDCState": "control",
    "KnownModelController": "control",
    "KnownModelState": "control",
    "LawTerms": "control",
    "MFACController": "control",
    "MRACController": "control",
    "STRController": "control",
    "NNGDCEController": "control",
    "OnlineController": "control",
    "linearised_control_law": "control",
    "linearised_law_terms": "control",
    "MODES": "control",
    "Policy": "control",
    "PolicyIOSystem": "control",
    "q3_for_mode": "control",
    "RLSCEController": "control",
    "solve_law": "control",
    "StateField": "control",
    "StepResult": "control",
    "ut_control_law": "control",
    "ut_law_terms": "control",
    # study
    "build_controller": "study",
    "check_one_step_gain": "study",
    "horizon_for_problem": "study",
    "problem_defaults": "study",
    "problem_scales": "study",
    "step_nonlinearity": "study",
    "problem_horizon": "study",
    "predictive_regressor": "study",
    "closed_loop": "study",
    "controller_applies": "study",
    "controller_names": "study",
    "draw_trial_inputs": "study",
    "figure2_trials": "study",
    "PAPER": "study",
    "OneStepGainReport": "study",
    "Problem": "study",
    "StudyResult": "study",
    "run_study": "study",
    "PAPER_TABLE1": "study",
    "register_controller": "study",
    "run_closed_loop": "study",
    "run_table1": "study",
    "Scenario": "study",
    "scenario_inputs": "study",
    "simulate": "study",
    "Table1Result": "study",
    "tracking_cost": "study",
    "trial_noise": "study",
    "trial_streams": "study",
    "Trial": "study",
    "tune": "study",
    "TuningResult": "study",
    "read_settings": "study",
    "write_settings": "study",
    # report
    "plot_controls": "report",
    "plot_cost_distribution": "report",
    "plot_figure2": "report",
    "plot_suite": "report",
    "plot_uncertainty": "report",
}


#: The layers, importable as attributes (``dualadapt.study``).
_SUBPACKAGES = (
    "model",
    "estimation",
    "control",
    "study",
    "problems",
    "report",
    "preset",
)


def __getattr__(name: str):
    if name in _SUBPACKAGES:
        return importlib.import_module(f".{name}", __name__)
    module = _PUBLIC.get(name)
    if module is None:
        raise AttributeError(f"module 'dualadapt' has no attribute {name!r}")
    value = getattr(importlib.import_module(f".{module}", __name__), name)
    globals()[name] = value  # later lookups skip this function
    return value


def __dir__():
    return sorted([*globals(), *_PUBLIC, *_SUBPACKAGES])


__all__ = ["__version__", *_PUBLIC]
