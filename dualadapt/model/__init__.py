"""The model layer: what the plant is and what the controller's networks are.

- :mod:`.affine`: the regressor x_k and the input-affine map of (1).
- :mod:`.networks`: the sigmoid MLPs f~ (2) and G~ (3), Definition 3.
- :mod:`.basis`, :mod:`.composite`: models linear in their weights, and sums
  of models in one weight vector (the ARX + MLP model).
- :mod:`.scaled`: a model on normalised signals (network inputs and outputs of
  order one whatever the plant's units).
- :mod:`.plants`: input-affine plants (1) as discrete ``ct.NonlinearIOSystem``.
- :mod:`.signals`: the Section IV reference.
- :mod:`.sampled`: continuous plants under a zero-order hold (``sampled_system``).
- :mod:`.broadcast`, :mod:`.stepping`: any discrete plant stepped for a batch of
  trials, batched only where its functions are checked to broadcast.
"""

from .affine import RegressorLayout, affine_output
from .basis import BasisApproximator, gaussian_rbf, rbf_approximator
from .composite import RESIDUAL_PRIOR, SumApproximator, linear_residual_approximator
from .networks import NetworkLayout, sigmoid
from .nominal import NominalModel, constant_gain
from .plants import AffinePlant, affine_plant, paper_f, paper_G, paper_plant
from .sampled import IntegrationError, SampledSystem, sampled_system
from .scaled import ScaledApproximator, SignalScales
from .signals import filtered_square_wave, paper_reference
from .stepping import (
    BatchPlant,
    PlantSignals,
    batch_plant,
    output_noise_system,
    plant_signals,
)

__all__ = [
    "AffinePlant",
    "BasisApproximator",
    "BatchPlant",
    "IntegrationError",
    "PlantSignals",
    "SampledSystem",
    "ScaledApproximator",
    "SignalScales",
    "batch_plant",
    "output_noise_system",
    "plant_signals",
    "rbf_approximator",
    "RESIDUAL_PRIOR",
    "SumApproximator",
    "linear_residual_approximator",
    "sampled_system",
    "NetworkLayout",
    "NominalModel",
    "constant_gain",
    "RegressorLayout",
    "affine_output",
    "affine_plant",
    "filtered_square_wave",
    "gaussian_rbf",
    "paper_G",
    "paper_f",
    "paper_plant",
    "paper_reference",
    "sigmoid",
]
