"""The controller registry: the rows a study can run, by name.

Each name maps to a factory ``factory(scenario) -> PolicyIOSystem`` that
builds the controller for a scenario's settings (sizes, weights, noise,
input bound). The CLI and :func:`dualadapt.run_table1` look names up here;
nothing parses a name at run time. Register your own with
:func:`register_controller`.
"""

from __future__ import annotations

import inspect
from collections.abc import Callable

import numpy as np

from .._validation import check_choice, parameter_error
from ..control.baselines import (
    GPCController,
    IntegratorGainController,
    KnownModelController,
    MFACController,
    MRACController,
    NNGDCEController,
    RLSCEController,
    STRController,
)
from ..control.baselines.gpc import GPC_PRESET
from ..control.baselines.mfac import MFAC_PRESET
from ..control.baselines.rls_ce import RLS_PRESET
from ..control.baselines.self_tuning import STR_PRESET
from ..control.dual import DualIDCController
from ..control.policy import PolicyIOSystem
from ..model.basis import BasisApproximator
from ..model.composite import _unit_basis  # the constant basis, G~ = b
from ..model.plants import AffinePlant
from .defaults import predictive_regressor, problem_horizon
from .scenario import PAPER_TABLE1, Scenario

__all__ = [
    "ALL_CONTROLLERS",
    "NotApplicable",
    "CONTROLLERS",
    "build_controller",
    "controller_applies",
    "controller_names",
    "register_controller",
]

_FACTORIES: dict[str, Callable[[Scenario], PolicyIOSystem]] = {}


def register_controller(
    name: str, factory: Callable[[Scenario], PolicyIOSystem], *, replace=False
) -> None:
    """Register ``factory(scenario) -> controller`` under ``name``.

    Parameters
    ----------
    name : str
        Row name, e.g. ``"UKF-Dual"``.
    factory : callable
        Builds the controller for a :class:`Scenario`.
    replace : bool
        Allow replacing an existing entry.
    """
    owner = "register_controller"
    if not isinstance(name, str) or not name:
        raise parameter_error("name", owner, "be a non-empty str", name, TypeError)
    if not callable(factory):
        raise parameter_error("factory", owner, "be callable", factory, TypeError)
    if name in _FACTORIES and not replace:
        raise parameter_error(
            "name", owner, "not be registered already (pass replace=True)", name
        )
    _FACTORIES[name] = factory


def controller_names() -> tuple[str, ...]:
    """Every registered controller, in registration (table) order."""
    return tuple(_FACTORIES)


def build_controller(name: str, scenario: Scenario, **settings) -> PolicyIOSystem:
    """The controller registered as ``name``, built for ``scenario``.

    Parameters
    ----------
    name : str
        One of :func:`controller_names`, e.g. ``"UKF-Dual"``.
    scenario : Scenario
        Supplies Q1, Q2, R, the input bound and the UT settings.
    **settings
        Keyword arguments of the controller's constructor in place of its
        defaults, for the factories that take them (RLS-CE's ``P0`` and
        ``Q_theta``, the baselines MRAC, STR, GPC, MFAC and NN-GD-CE;
        :func:`~dualadapt.tune` tunes them). On a scenario with ``scales``
        the settings that carry units are read in normalised units (RLS-CE's
        P0 and Q_theta per parameter's squared unit; GPC's ``lam``, MFAC's
        ``lambda_``, ``Phi1``, ``b2``, STR's ``b_min`` times powers of
        s_y / s_u), unlike the constructors, which take the plant's.

    Returns
    -------
    PolicyIOSystem
    """
    factory = _FACTORIES.get(name)
    if factory is None:
        check_choice(
            name,
            _FACTORIES,
            "controllers",
            "build_controller",
            f"be among {list(_FACTORIES)}",
        )
    if not settings:
        return factory(scenario)
    try:
        inspect.signature(factory).bind(scenario, **settings)
    except TypeError:
        raise parameter_error(
            "settings",
            "build_controller",
            f"be keyword arguments the factory of {name!r} takes",
            sorted(settings),
            TypeError,
        ) from None
    return factory(scenario, **settings)


def _idc_row(estimator: str, mode: str):
    def factory(scenario: Scenario):
        return scenario.with_(estimator=estimator, mode=mode).controller()

    return factory


def _predictive_row(estimator: str):
    """The predictive dual row: the probing law composed with a horizon
    from the problem (:func:`~dualadapt.study.horizon_for_problem`, unless
    the scenario sets ``horizon``). Where H > 1 (u_k does not show at once
    in y_{k+1}, or the plant answers the wrong way: a plant with
    dynamics) on the ARX + MLP model with at least n - 1 past inputs in
    its regressor (:func:`predictive_controller`); where H = 1 it is the
    one-step probing row itself, whose law the predictive law is at H = 1."""

    def factory(scenario: Scenario):
        horizon = predictive_horizon(scenario)
        if horizon == 1:
            return scenario.with_(estimator=estimator, mode="probing").controller()
        return predictive_controller(scenario, estimator, horizon)

    return factory


def predictive_horizon(scenario: Scenario) -> int:
    """The horizon of the predictive rows on ``scenario``.

    The scenario's ``horizon``, or where it sets none the problem's
    (:func:`~dualadapt.study.problem_horizon`).

    Parameters
    ----------
    scenario : Scenario

    Returns
    -------
    int
    """
    return scenario.horizon or problem_horizon(scenario.problem, scenario.dt)


def predictive_controller(scenario: Scenario, estimator: str, horizon: int):
    """The predictive rows' controller for H > 1, at any horizon.

    The probing law composed with the horizon, on the ARX + MLP model
    (:data:`PREDICTIVE_APPROXIMATOR`) with the regressor of
    :func:`predictive_regressor`.

    Parameters
    ----------
    scenario : Scenario
    estimator : {"ukf", "ekf", "srukf"}
    horizon : int

    Returns
    -------
    DualIDCController
    """
    return scenario.with_(
        problem=predictive_regressor(scenario.problem),
        estimator=estimator,
        mode="probing",
        horizon=horizon,
        approximator=PREDICTIVE_APPROXIMATOR,
    ).controller()


#: The model of the predictive rows: the paper's MLPs plus an affine ARX
#: part (:func:`~dualadapt.model.composite.linear_residual_approximator`).
PREDICTIVE_APPROXIMATOR = "arx-mlp"


def _cost_weights(scenario: Scenario) -> dict:
    """Q1, Q2 and Q_delta keyword arguments, relative to the scenario's
    scales where it has them (:meth:`Scenario.cost_weights`)."""
    return dict(zip(("Q1", "Q2", "Q_delta"), scenario.cost_weights(), strict=True))


class NotApplicable(ValueError):
    """A registered controller that cannot run on a study's plant."""


def controller_applies(name: str, scenario: Scenario) -> bool:
    """Whether the controller registered as ``name`` can run on ``scenario``.

    A row such as Known-model (which needs the plant's true f and G) or the
    one-weight gain rows (s = n = 1, p = 0) applies to some problems only;
    its factory says so by raising ``NotApplicable`` (:mod:`dualadapt.study.registry`).

    Parameters
    ----------
    name : str
        One of :func:`controller_names`.
    scenario : Scenario

    Returns
    -------
    bool
        False where the factory raises ``NotApplicable``; any other
        error (an unknown name, a bad setting) propagates.

    Examples
    --------
    >>> import dualadapt as da
    >>> from dualadapt.study.registry import controller_applies
    >>> controller_applies("Known-model", da.PAPER)
    True
    >>> controller_applies("Gain-CE", da.PAPER)  # the paper's plant has s = 2
    False
    """
    try:
        build_controller(name, scenario)
    except NotApplicable:
        return False
    return True


def _known_model(scenario: Scenario):
    plant = scenario.plant()
    if not isinstance(plant, AffinePlant):
        raise NotApplicable(
            f"Known-model needs a plant with a known input-affine form (an "
            f"AffinePlant); the '{scenario.problem.name}' plant is a "
            f"{type(plant).__name__}, so it has no true f and G to give the law."
        )
    return KnownModelController(
        plant,
        **_cost_weights(scenario),
        u_max=scenario.u_max,
    )


def _rls_ce(scenario: Scenario, P0: float | None = None, Q_theta: float | None = None):
    """RLS-CE; P0 = c and Q_theta = c (default ``RLS_PRESET``) stand for c I,
    and with the scenario's scales for c times each parameter's squared unit
    (:func:`_arx_units`), B_0 = S_y S_u^-1 (I in normalised units)."""
    eye = np.eye(scenario.s)
    pr = scenario.problem
    P0 = RLS_PRESET["P0"] if P0 is None else P0
    Q_theta = RLS_PRESET["Q_theta"] if Q_theta is None else Q_theta
    units = _arx_units(scenario)
    theta0 = None
    if scenario.scales is not None:
        dx = scenario.s * (pr.n + pr.p)
        theta0 = np.zeros((scenario.s, dx + scenario.s + 1))
        theta0[:, dx : dx + scenario.s] = scenario.nominal_gain()
    return RLSCEController(
        scenario.s,
        pr.n,
        pr.p,
        **_cost_weights(scenario),
        P0=np.diag(P0 * units**2),
        Q_theta=np.diag(Q_theta * units**2),
        theta0=theta0,
        R=scenario.r * eye,
        u_max=scenario.u_max,
        dt=scenario.dt,
    )


def _arx_units(scenario: Scenario) -> np.ndarray:
    """The unit of each parameter of RLS-CE's Theta (row by row: the
    coefficients of x, of u, the constant), on the scenario's scales: output
    i's scale over that of the signal it multiplies; ones without scales."""
    pr, s = scenario.problem, scenario.s
    d = s * (pr.n + pr.p) + s + 1
    sc = scenario.scales
    if sc is None:
        return np.ones(s * d)
    x = np.concatenate([np.tile(sc.y_scale, pr.n), np.tile(sc.u_scale, pr.p)])
    per_signal = np.concatenate([x, sc.u_scale, [1.0]])
    return (sc.y_scale[:, None] / per_signal[None, :]).ravel()


def _mrac(scenario: Scenario, **settings):
    return MRACController(
        scenario.s, offset=True, u_max=scenario.u_max, dt=scenario.dt, **settings
    )


def _gain_scale(scenario: Scenario) -> float:
    """g = s_y / s_u (geometric mean over channels), the unit of an input
    gain on the scenario's scales; 1 without scales."""
    sc = scenario.scales
    if sc is None:
        return 1.0
    return float(np.exp(np.mean(np.log(sc.y_scale / sc.u_scale))))


def _scaled_defaults(scenario: Scenario, settings: dict, units: dict) -> dict:
    """The baseline's settings that carry units, on the scenario's scales
    (``units``: name -> (preset value, power of g)): the preset's, or the
    caller's, read in normalised units and times g^power, so that a tuned
    value means the same on every plant."""
    g = _gain_scale(scenario)
    if g == 1.0:
        return settings
    out = dict(settings)
    for k, (preset_value, power) in units.items():
        value = out.get(k, preset_value)
        out[k] = value * g**power
    return out


def _str(scenario: Scenario, **settings):
    # b_min guards |B(1)|, an input gain
    settings = _scaled_defaults(scenario, settings, {"b_min": (STR_PRESET["b_min"], 1)})
    return STRController(scenario.s, u_max=scenario.u_max, dt=scenario.dt, **settings)


def _gpc(scenario: Scenario, **settings):
    # lam weighs Delta u^2 against the outputs' squared error: g^2
    settings = _scaled_defaults(scenario, settings, {"lam": (GPC_PRESET["lam"], 2)})
    return GPCController(scenario.s, u_max=scenario.u_max, dt=scenario.dt, **settings)


def _mfac(scenario: Scenario, **settings):
    # Phi is an input gain, lambda_ weighs Delta u^2 against ||Phi||^2 Delta u^2
    units = {
        "Phi1": (MFAC_PRESET["Phi1"], 1),
        "b2": (MFAC_PRESET["b2"], 1),
        "lambda_": (MFAC_PRESET["lambda_"], 2),
    }
    settings = _scaled_defaults(scenario, settings, units)
    return MFACController(scenario.s, u_max=scenario.u_max, dt=scenario.dt, **settings)


def _nn_gd_ce(scenario: Scenario, **settings):
    """NN-GD-CE on the scenario's networks, with its own spread of z_0 (the
    constructor's, the preset's 0.2, unless the row's settings give
    ``z0_bound``): ``Scenario.z0_bound`` is the dual rows' spread, which the
    fitted defaults narrow where H = 1 for the ARX + MLP model, and
    which made this MLP-only baseline worse on the plants tried
    (docs/reproduction.md, "Defaults that fit the problem")."""
    pr = scenario.problem
    return NNGDCEController(
        scenario.s,
        pr.n,
        pr.p,
        hidden_f=scenario.hidden_f,
        hidden_g=scenario.hidden_g,
        **_cost_weights(scenario),
        u_max=scenario.u_max,
        dt=scenario.dt,
        **settings,
    )


def _gain_row(mode: str):
    """The one-weight model y(k+1) = y(k) + b u(k): nominal f0 = y, G~ = b."""

    def factory(scenario: Scenario):
        pr = scenario.problem
        if (pr.s, pr.n, pr.p) != (1, 1, 0):
            raise NotApplicable(
                f"the one-weight gain rows model y(k+1) = y(k) + b u(k) and need "
                f"s = n = 1, p = 0; the '{pr.name}' problem has s = {pr.s}, "
                f"n = {pr.n}, p = {pr.p}"
            )
        prior = dict(pr.params)
        gain = BasisApproximator(
            _no_basis, _unit_basis, s=1, n=1, p=0, n_f=0, n_g=1, name="gain b"
        )
        return DualIDCController(
            1,
            1,
            0,
            approximator=gain,
            f0=_integrator_f0,
            mode=mode,
            probe_horizon=scenario.probe_horizon or _GAIN_PROBE_HORIZON,
            Q2=_GAIN_Q2 * np.eye(1),  # (11) -> the classical laws as Q2 -> 0
            R=scenario.r * np.eye(1),
            Q_rho=np.zeros((1, 1)),  # b is constant
            P0=prior.get("P0", 1.0) * np.eye(1),
            z0_bound=0.0,
            z0_center=prior.get("b0", 1.0),  # the prior mean b0
            u_max=scenario.u_max,
            dt=scenario.dt,
        )

    return factory


#: H of Gain-Probing: the gain is the same at every x, so what is learnt
#: serves the rest of the run (chosen on seed 1000: docs/reproduction.md).
_GAIN_PROBE_HORIZON = 10

#: Q2 of the gain rows: small, so HCE is u = -y / b_hat and cautious
#: u = -b_hat y / (b_hat^2 + P) up to 1e-9.
_GAIN_Q2 = 1e-9


def _no_basis(x):
    return np.zeros((*np.shape(x)[:-1], 0))


def _integrator_f0(x):
    return np.asarray(x)[..., -1:]  # f0 = y(k): the integrator is known


def _integrator_gain_row(law: str):
    """Åström and Helmersson's integrator: the Kalman filter of b and a law in
    the normalised hyperstate (:class:`IntegratorGainController`)."""

    def factory(scenario: Scenario):
        pr = scenario.problem
        prior = dict(pr.params)
        if (pr.s, pr.n, pr.p) != (1, 1, 0) or not {"b0", "P0"} <= prior.keys():
            raise NotApplicable(
                f"the integrator gain rows need Åström and Helmersson's problem, "
                f"y(k+1) = y(k) + b u(k) + e(k+1) with the prior b ~ N(b0, P0) "
                f"in the problem's params (s = n = 1, p = 0, params b0 and P0); "
                f"the '{pr.name}' problem has s = {pr.s}, n = {pr.n}, "
                f"p = {pr.p} and params {sorted(prior)}"
            )
        if not scenario.noise_var > 0:
            raise NotApplicable(
                "the integrator gain rows normalise by the noise's sigma and "
                f"need noise_var > 0; the scenario has {scenario.noise_var}"
            )
        return IntegratorGainController(
            prior["b0"],
            prior["P0"],
            scenario.noise_var,
            law=law,
            # the loss sum_{k=1}^{n_steps-1} y_k^2: y_0 is not the law's
            horizon=max(scenario.n_steps - 1, 1) if law == "optimal" else None,
            u_max=scenario.u_max,
            dt=scenario.dt,
        )

    return factory


_MODE_NAMES = {"hce": "HCE", "cautious": "Cautious", "dual": "Dual"}
for _estimator in ("ekf", "ukf"):
    for _mode, _label in _MODE_NAMES.items():
        register_controller(
            f"{_estimator.upper()}-{_label}", _idc_row(_estimator, _mode)
        )
register_controller("Known-model", _known_model)
register_controller("RLS-CE", _rls_ce)
for _mode, _label in _MODE_NAMES.items():  # the square-root UKF rows
    register_controller(f"SRUKF-{_label}", _idc_row("srukf", _mode))
register_controller("Gain-CE", _gain_row("hce"))
register_controller("Gain-Cautious", _gain_row("cautious"))
register_controller("Gain-IDC-Dual", _gain_row("dual"))
register_controller("Gain-Optimal", _integrator_gain_row("optimal"))
register_controller("Gain-AH-Dual", _integrator_gain_row("astrom-helmersson"))
register_controller("Gain-Probing", _gain_row("probing"))
register_controller("MRAC", _mrac)
register_controller("STR", _str)
register_controller("MFAC", _mfac)
register_controller("NN-GD-CE", _nn_gd_ce)
register_controller("GPC", _gpc)
for _estimator in ("ukf", "ekf", "srukf"):  # the probing law (ours)
    register_controller(
        f"{_estimator.upper()}-Probing", _idc_row(_estimator, "probing")
    )
for _estimator in ("ukf", "ekf", "srukf"):  # the predictive dual law (ours)
    register_controller(f"{_estimator.upper()}-Predictive", _predictive_row(_estimator))
assert tuple(PAPER_TABLE1) == controller_names()[:6]  # the paper's row order

#: The default table: the paper's six rows and the Known-model reference (the
#: same law with the true f and G).
CONTROLLERS = (*PAPER_TABLE1, "Known-model")

#: The controllers registered by the package, in table order.
ALL_CONTROLLERS = controller_names()
