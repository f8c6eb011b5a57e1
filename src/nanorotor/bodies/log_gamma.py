"""log Gamma(k) of the integers k = 0..1024: exactly the floats ``scipy.special.gammaln`` gives.

The multipole translations (:mod:`.multipole`) need the log-factorials of integers only. They
are read from a table that scipy wrote (``log_gamma.npy``, 8 kB; ``python -m
nanorotor.bodies.log_gamma`` writes it again) instead of calling ``scipy.special.gammaln``:
importing scipy.special, with scipy's array-API layer, takes 0.2-0.3 s, a quarter of
``nanorotor info``, for a dumbbell whose polarizability takes 0.01 s. tests/test_constants.py
checks every entry against scipy bitwise (a scipy whose values differ fails there); other
arguments go to scipy.special.
"""

from __future__ import annotations

from functools import lru_cache
from pathlib import Path

import numpy as np

__all__ = ["TABLE", "SIZE", "gammaln"]

#: the table: float64 log Gamma(k) for k = 0, 1, ..., SIZE - 1 (k = 0: inf)
TABLE = Path(__file__).with_name("log_gamma.npy")
#: its length; the multipole solutions use k up to 515 (a dimer at the largest lmax, 256)
SIZE = 1025


@lru_cache(maxsize=1)
def _table() -> np.ndarray:
    table = np.load(TABLE)
    table.setflags(write=False)
    return table


def gammaln(k) -> np.ndarray:
    """``scipy.special.gammaln(k)`` (float64) of an integer array ``k``: from the table where
    every entry is in it, else from scipy."""
    k = np.asarray(k)
    table = _table()
    if k.dtype.kind in "iu" and (k.size == 0 or (k.min() >= 0 and k.max() < table.size)):
        return table[k]
    from scipy.special import gammaln as scipy_gammaln

    return scipy_gammaln(k)


def main() -> None:  # pragma: no cover - writes the table
    from scipy.special import gammaln as scipy_gammaln

    np.save(TABLE, scipy_gammaln(np.arange(SIZE, dtype=np.float64)))


if __name__ == "__main__":  # pragma: no cover
    main()
