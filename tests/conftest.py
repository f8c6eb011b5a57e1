import numpy as np
import pytest

from nanorotor.system import System


@pytest.fixture(scope="session")
def paper_system() -> System:
    """The paper's dumbbell and trap (omega set to 2.19e6 rad/s), no feedback."""
    return System()


@pytest.fixture
def rng():
    return np.random.default_rng(12345)
