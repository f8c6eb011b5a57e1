"""Feedback: measured signals (one object each) and the parametric feedback law.

``signals``: what is measured (q, q q', its gradient; ideal terms or a computed detector);
``parametric``: how the laser power responds, m(t) = max(0, 1 + chi(t) R^2 q q'), with chi
schedules, modulation limits, detection noise and delay; ``compiled``: the signals' form for the
numba kernels (imported by the kernels only); ``rigid_detector``: a general rigid body's
computed detector signal, its coefficient array and the numba rate vector for the rigid kernel
(imported where used: it loads numba).
"""

from .parametric import Feedback, modulation
from .signals import (
    SIGNALS,
    TERMS,
    DetectorSignal,
    MeasuredSignal,
    Signal,
    parse_signal,
    signal_product,
)

__all__ = [
    "SIGNALS",
    "TERMS",
    "DetectorSignal",
    "Feedback",
    "MeasuredSignal",
    "Signal",
    "modulation",
    "parse_signal",
    "signal_product",
]
