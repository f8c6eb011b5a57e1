"""nanorotor.constants gives exactly the floats of scipy.constants (the modules read their
constants from it so that ``nanorotor info`` does not import scipy.constants)."""

from __future__ import annotations

import scipy.constants as scipy_sc

from nanorotor import constants


def test_constants_are_scipys_floats_bitwise():
    for name in constants.__all__:
        ours, theirs = getattr(constants, name), getattr(scipy_sc, name)
        assert type(ours) is float
        assert ours.hex() == float(theirs).hex(), name
    assert constants.atomic_mass == scipy_sc.physical_constants["atomic mass constant"][0]
