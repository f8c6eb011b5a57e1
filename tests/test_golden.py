"""The numbers do not change under refactoring: small results files written by an earlier commit
(tests/golden/make_golden.py) are recomputed with the code under test and compared bitwise.

Each case reruns with another chunk size and two workers, so the comparison also checks that the
results depend on neither. A failure here means a change altered numbers: if that was meant,
regenerate the files and say why in the commit.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest
import xarray as xr

sys.path.insert(0, str(Path(__file__).parent / "golden"))

from cases import CASES, SWEEP_BASE, SWEEP_SPEC  # noqa: E402

from nanorotor import parse_config, run_ensemble  # noqa: E402

DATA = Path(__file__).parent / "golden" / "data"


def _assert_same(new: Path, old: Path) -> None:
    with xr.open_dataset(new) as a, xr.open_dataset(old) as b:
        assert sorted(a.data_vars) == sorted(b.data_vars)
        for name in list(b.data_vars) + list(b.coords):
            x, y = a[name].values, b[name].values
            assert x.dtype == y.dtype and x.shape == y.shape, name
            assert np.array_equal(x, y, equal_nan=x.dtype.kind == "f"), (
                f"{name}: max |diff| {np.nanmax(np.abs(x - y)) if x.dtype.kind == 'f' else '-'}"
            )
        # the data must not be trivial (a golden file of zeros would compare equal to anything)
        if "energy" in b:
            assert np.all(np.isfinite(b.energy.values)) and float(b.energy.std()) > 0


@pytest.mark.parametrize("name", sorted(CASES))
def test_results_are_bitwise_those_of_the_golden_file(tmp_path, name):
    config = parse_config(CASES[name], name)
    out = run_ensemble(config, tmp_path / f"{name}.nc", workers=2, chunk_size=4)
    _assert_same(out, DATA / f"{name}.nc")


def test_sweep_is_bitwise_that_of_the_golden_file(tmp_path):
    from nanorotor.sweeps import run_sweep

    out = run_sweep(SWEEP_BASE, SWEEP_SPEC, tmp_path / "sweep.nc", workers=1)
    _assert_same(out, DATA / "sweep.nc")
