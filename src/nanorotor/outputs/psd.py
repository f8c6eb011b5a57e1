"""Ensemble-averaged one-sided power spectral density of a series (``<var>_psd``).

Per trajectory ``scipy.signal.welch`` with a Hann window of ``nperseg`` samples (the segment
length in seconds over the sample interval), scipy's default overlap (nperseg // 2), constant
detrending and density scaling, one-sided: PSD in (variable units)^2/Hz over frequencies
0 .. fs/2 (Hz), fs = 1/sample_interval. The trajectories' PSDs are summed within each
canonical block in index order, the block sums are added in block order, and the total is
divided by N, so the result is bitwise independent of the chunking and equal to
``welch(x, ...)[1].mean(axis=0)`` over the full (N, S) array to rounding (tested to 1e-12).

Cost: (nperseg // 2 + 1) x 8 bytes per block in the checkpoints and once merged.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

__all__ = ["PSDPartial", "segment_samples", "psd_frequencies"]

from .reduction import BlockedPartial, register


def segment_samples(segment_length: float, sample_interval: float) -> int:
    """Samples per Welch segment: ``segment_length / sample_interval`` (both in s), which must
    be a whole number >= 2 (to 1e-6 relative)."""
    ratio = float(segment_length) / float(sample_interval)
    n = int(round(ratio))
    if n < 2 or abs(ratio - n) > 1e-6 * ratio:
        raise ValueError(
            f"PSD segment {segment_length:g} s must be a whole number (>= 2) of sample "
            f"intervals {sample_interval:g} s (ratio {ratio:.6g})"
        )
    return n


def psd_frequencies(nperseg: int, sample_interval: float) -> np.ndarray:
    """Frequencies (Hz) of the one-sided PSD: k / (nperseg dt), k = 0 .. nperseg // 2."""
    return np.fft.rfftfreq(int(nperseg), d=float(sample_interval))


def welch_rows(rows: np.ndarray, sample_interval: float, nperseg: int) -> np.ndarray:
    """Per-row one-sided Welch PSD (n, nperseg // 2 + 1) ((units)^2/Hz) of ``rows`` (n, S)."""
    rows = np.asarray(rows, dtype=np.float64)
    if rows.shape[-1] < nperseg:
        raise ValueError(f"PSD segment of {nperseg} samples is longer than the series")
    from scipy import signal  # here: scipy.signal takes ~1 s to import (nanorotor info)

    _, pxx = signal.welch(
        rows, fs=1.0 / sample_interval, window="hann", nperseg=int(nperseg), axis=-1
    )
    return pxx


@register
class PSDPartial(BlockedPartial):
    """Trajectory-averaged Welch PSD. Parameters: ``sample_interval`` (s), ``nperseg``
    (samples per segment). ``result()``: {"psd": (F,), "frequency": (F,) in Hz}."""

    kind = "psd"
    param_names = ("sample_interval", "nperseg", "start", "stop")

    def _validate_params(self) -> None:
        n = self.params["nperseg"]
        if n != math.floor(n) or n < 2 or not self.params["sample_interval"] > 0:
            raise ValueError(f"bad PSD parameters {self.params}")
        i0, i1 = self.params["start"], self.params["stop"]
        if i0 != math.floor(i0) or i1 != math.floor(i1) or not 0 <= i0 < i1:
            raise ValueError(f"bad PSD sample range {self.params}")

    def _block(self, rows: np.ndarray) -> dict[str, np.ndarray]:
        i0, i1 = int(self.params["start"]), int(self.params["stop"])
        pxx = welch_rows(
            rows[:, i0:i1], self.params["sample_interval"], int(self.params["nperseg"])
        )
        total = pxx[0].copy()
        for i in range(1, pxx.shape[0]):
            total = total + pxx[i]
        return {"sum": total}

    def _combine(self, acc: Any, summary: dict[str, np.ndarray]) -> Any:
        if acc is None:
            return {"sum": summary["sum"]}
        return {"sum": acc["sum"] + summary["sum"]}

    def _finish(self, acc: Any) -> dict[str, np.ndarray]:
        freq = psd_frequencies(int(self.params["nperseg"]), self.params["sample_interval"])
        return {"psd": acc["sum"] / self.total, "frequency": freq}
