"""What stands in for scipy so that ``nanorotor info`` imports none of it: nanorotor.constants
gives exactly the floats of scipy.constants, bodies.log_gamma those of scipy.special.gammaln."""

from __future__ import annotations

import numpy as np
import scipy.constants as scipy_sc
from scipy.special import gammaln as scipy_gammaln

from nanorotor import constants
from nanorotor.bodies import log_gamma


def test_constants_are_scipys_floats_bitwise():
    for name in constants.__all__:
        ours, theirs = getattr(constants, name), getattr(scipy_sc, name)
        assert type(ours) is float
        assert ours.hex() == float(theirs).hex(), name
    assert constants.atomic_mass == scipy_sc.physical_constants["atomic mass constant"][0]


def test_log_gamma_table_is_scipys_gammaln_bitwise():
    k = np.arange(log_gamma.SIZE)
    table = log_gamma.gammaln(k)
    assert table.dtype == np.float64 and table.shape == (log_gamma.SIZE,)
    assert table.tobytes() == scipy_gammaln(k).tobytes()
    assert table.tobytes() == scipy_gammaln(k.astype(float)).tobytes()
    grid = np.add.outer(k[:40], k[:40]) + 1  # as the translations index it
    assert log_gamma.gammaln(grid).tobytes() == scipy_gammaln(grid).tobytes()
    beyond = np.array([3, log_gamma.SIZE + 7])  # outside the table: scipy's
    assert log_gamma.gammaln(beyond).tobytes() == scipy_gammaln(beyond).tobytes()
