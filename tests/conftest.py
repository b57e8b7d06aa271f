import numpy as np
import pytest


@pytest.fixture
def rng():
    return np.random.default_rng(20261214)


def random_spd(rng, n, scale=1.0):
    """A well-conditioned random symmetric positive definite matrix."""
    A = rng.normal(size=(n, n))
    return scale * (A @ A.T / n + 0.5 * np.eye(n))
