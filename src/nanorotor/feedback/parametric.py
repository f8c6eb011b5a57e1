"""Parametric feedback: the power modulation m(t) and chi schedules.

The laser power, hence the potential U and its torque, is multiplied by (paper Eqs. 20-21)

    m(t) = max(0, 1 + chi(t) R^2 q q'),

where q q' is the measured signal (nanorotor.feedback.signals) and R the particle's feedback
length (the sphere radius of a dumbbell). A laser's power cannot be negative, so m is clipped
at 0; results count the clipped samples. ``clip_modulation=False`` lets m go below 0 (the
paper's equations as written, which may be what its simulations did; not a physical laser).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from .signals import SIGNALS, DetectorSignal, MeasuredSignal, Signal, parse_signal

__all__ = ["Feedback", "FeedbackLaw", "modulation"]


def modulation(qqdot: np.ndarray | float, strength: float, length: float) -> np.ndarray:
    """Unclipped modulation 1 + chi R^2 q q' (dimensionless); clip with ``np.maximum(0, .)``."""
    return 1.0 + strength * length**2 * np.asarray(qqdot)


@dataclass(frozen=True)
class FeedbackLaw:
    """What every body's feedback shares (mixed into :class:`Feedback` and
    ``nanorotor.models.rigid.RigidFeedback``): the piecewise-constant chi(t) of ``strength`` and
    ``schedule``, the modulation bounds (``max_modulation``, ``clip_modulation``), and the lab's
    detection noise (``detection_noise``, one-sided PSD in s^-2/Hz on the measured q q') and
    ``delay`` (s). The subclass says whether its signal has terms (``has_terms``) and adds
    ``clip_modulation`` after its own fields (positional order of before)."""

    signal: str = "none"
    strength: float = 0.0
    schedule: tuple[tuple[float, float], ...] = field(default_factory=tuple)
    #: |m - 1| <= max_modulation (None: only m >= 0, a laser cannot have negative power)
    max_modulation: float | None = None
    #: one-sided PSD (s^-2/Hz) of white noise added to the measured q q' (0: perfect detection)
    detection_noise: float = 0.0
    #: the modulation uses the signal measured this long before (s)
    delay: float = 0.0
    # clip_modulation: each subclass's own last field (bool; False: m may go below 0)

    @property
    def has_terms(self) -> bool:  # pragma: no cover - every subclass says
        raise NotImplementedError

    def _check_detector(self, detector: str) -> None:
        """``detector`` is "ideal" or one that measures the config's signal ("pbs45": py,
        "split": pz)."""
        allowed = {"ideal": None, "pbs45": "py", "split": "pz"}
        if detector not in allowed:
            raise ValueError(
                f"feedback detector must be one of {', '.join(allowed)}; got {detector!r}"
            )
        need = allowed[detector]
        if need is not None and self.signal not in (need, "none"):
            raise ValueError(
                f"feedback detector {detector!r} measures {need}; "
                f"use signal = {need!r} (got {self.signal!r})"
            )

    def _check_law(self) -> None:
        """The checks of the shared fields (ValueError naming the field and value)."""
        if not (math.isfinite(self.strength) and self.strength >= 0):
            raise ValueError(f"feedback strength must be >= 0 (s/m^2), got {self.strength!r}")
        times = [t for t, _ in self.schedule]
        if any(not (math.isfinite(t) and t >= 0) for t in times):
            raise ValueError(f"feedback schedule times must be >= 0 (s), got {times!r}")
        if any(b <= a for a, b in zip(times, times[1:], strict=False)):
            raise ValueError(f"feedback schedule times must increase strictly, got {times!r}")
        for _, s in self.schedule:
            if not (math.isfinite(s) and s >= 0):
                raise ValueError(f"feedback schedule strengths must be >= 0, got {s!r}")
        if self.max_modulation is not None and not (
            math.isfinite(self.max_modulation) and self.max_modulation >= 0
        ):
            raise ValueError(f"feedback max_modulation must be >= 0, got {self.max_modulation!r}")
        for name in ("detection_noise", "delay"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v >= 0):
                raise ValueError(f"feedback {name} must be >= 0 and finite, got {v!r}")

    @property
    def active(self) -> bool:
        """Whether any feedback is applied at any time."""
        return self.has_terms and (self.strength > 0 or any(s > 0 for _, s in self.schedule))

    @property
    def breakpoints(self) -> tuple[float, ...]:
        """Times (s) at which chi changes."""
        return tuple(t for t, _ in self.schedule)

    def strength_table(self) -> tuple[np.ndarray, np.ndarray]:
        """(times, values) arrays of the piecewise-constant chi(t) (s, s/m^2), times[0] = 0
        (for kernels); values 0 without a signal."""
        times = np.array([0.0] + [t for t, _ in self.schedule], dtype=float)
        values = np.array([self.strength] + [s for _, s in self.schedule], dtype=float)
        if not self.has_terms:
            values[:] = 0.0
        return times, values

    def strength_at(self, t: float | np.ndarray) -> np.ndarray:
        """chi(t) (s/m^2), right-continuous: chi jumps *at* each schedule time."""
        times = np.array([0.0] + [t_ for t_, _ in self.schedule])
        values = np.array([self.strength] + [s for _, s in self.schedule])
        idx = np.searchsorted(times, np.asarray(t, dtype=float), side="right") - 1
        return values[np.clip(idx, 0, len(values) - 1)]

    def clip_bounds(self) -> tuple[float, float]:
        """(m_min, m_max) of the clipped modulation (m_min = -inf when not clipped at 0)."""
        floor = 0.0 if self.clip_modulation else -math.inf
        if self.max_modulation is None:
            return floor, math.inf
        return max(floor, 1.0 - self.max_modulation), 1.0 + self.max_modulation


@dataclass(frozen=True)
class Feedback(FeedbackLaw):
    """A feedback signal and a piecewise-constant strength chi(t) (s/m^2).

    ``strength`` holds from t = 0; each ``(time, strength)`` pair of ``schedule`` sets chi from
    that time on (right-continuous), e.g. the ramp of Fig. 4(a).
    """

    #: "ideal" (q from the orientation) or a detector: "pbs45" (signal py), "split" (pz)
    detector: str = "ideal"
    #: the detector's calibrated response (detection.detector_quadratic_form); set by System
    detector_form: tuple[float, ...] | None = None
    #: False: m = 1 + chi R^2 q q' may go below 0 (an inverted potential; not a real laser)
    clip_modulation: bool = True

    def __post_init__(self) -> None:
        self._check_detector(self.detector)
        if self.signal not in SIGNALS:
            raise ValueError(
                f"feedback signal must be one of {', '.join(SIGNALS)}; got {self.signal!r}"
            )
        self._check_law()

    @property
    def has_terms(self) -> bool:
        """Whether the signal has any term (not ``"none"``)."""
        return self.signal != "none"

    @property
    def measured(self) -> MeasuredSignal:
        """The signal object: the ideal signal, or the calibrated detector when one is set."""
        if self.detector_form is not None:
            return DetectorSignal(self.detector, self.detector_form)
        return parse_signal(self.signal)

    @property
    def kernel_signal(self) -> MeasuredSignal:
        """The signal the kernels apply: ``measured`` when feedback is active, else none."""
        return self.measured if self.active else Signal(())

    def product(self, n: np.ndarray, ndot: np.ndarray) -> np.ndarray:
        """The measured q q' (1/s) of this feedback: ideal signal or calibrated detector."""
        return self.measured.product(n, ndot)
