"""Detector traces: the 45-degree PBS (``p45``) and split-detector (``px``) outputs (W).

The simulated counterpart of an oscilloscope trace: along each trajectory, the signals of
``docs/detection.md`` for the sampled long axis n. No formula lives here: n -> (alpha, beta)
by :func:`nanorotor.state.angles_from_axis`, the induced dipole by
:func:`nanorotor.detection.induced_dipole` (radiation reaction and focal-field model as there),
the powers by :func:`nanorotor.detection.signals_from_dipole` with the aperture integrals of
:func:`nanorotor.detection.detector_kernels` computed once per model (route "dipole",
1.5 us per sample). For linear polarisation with the paraxial field the same powers are an exact
quadratic form in v = n_x n (:func:`nanorotor.detection.detector_quadratic_form`, docs
"Feedback on the detector signal"): P(n) = P(v0) + q(n) slope, with q
:func:`nanorotor.detection.detector_signal` and P(v0) the dipole route at n = x (route
"quadratic_form", 0.2 us per sample; agrees with "dipole" to ~1e-14 of the signal scale,
tested). ``method="auto"`` takes the quadratic form where it applies. The particle sits at the
axial offset of the radiation-pressure force balance (``axial_offset_force_balance``, the
offset the detector-based feedback uses) unless another is given.

A general rigid body (:class:`nanorotor.rigid_system.RigidSystem`; route "tensor"): the samples
are its quaternions q (body -> lab), the lab tensor alpha_lab = R(q) A R(q)^T with A the
body-frame effective polarizability (:func:`nanorotor.detection.effective_polarizability_tensor`,
radiation reaction on the principal values), and the powers
:func:`nanorotor.detection.detector_signals_from_polarizability` with the same aperture kernels
(the same dipole, p = alpha_lab E_inc, and the same optics as the symmetric route; for a
symmetric top they agree with it to ~1e-14 of the signal scale, tested). The offset is the force
balance of the body's tensor at its equilibrium orientation
(:func:`nanorotor.detection.axial_offset_force_balance_tensor`).

Detection noise (optional): white, one-sided PSD ``noise_psd`` in W^2/Hz, added per sample as
sigma * N(0, 1) with sigma = sqrt(noise_psd / (2 dt)) (dt the sample interval), so the trace's
Welch PSD has the flat level noise_psd. Trajectory k's noise comes from
``numpy.random.default_rng((seed, STREAM_DETECTOR, k))`` -- a stream of its own, independent
of the chunking -- drawing (2, S) standard normals: row 0 for p45, row 1 for px (so p45's noise
does not depend on whether px is requested); the stream id lives in :mod:`nanorotor.streams`.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from ..detection import (
    DETECTORS,
    DetectorKernels,
    axial_offset_force_balance,
    axial_offset_force_balance_tensor,
    detector_kernels,
    detector_quadratic_form,
    detector_signal,
    detector_signals_from_polarizability,
    effective_polarizability_tensor,
    induced_dipole,
    signals_from_dipole,
)
from ..models.rigid import rotation_matrix
from ..state import angles_from_axis
from ..streams import STREAM_DETECTOR, detector_generator
from ..system import System

if TYPE_CHECKING:  # pragma: no cover
    from ..rigid_system import RigidSystem

__all__ = [
    "DETECTOR_SIGNALS",
    "DETECTOR_ATTRS",
    "STREAM_DETECTOR",
    "DetectorModel",
    "detector_model",
    "detector_generator",
    "detector_traces",
]

#: stream id of the detection noise on the traces (to move to nanorotor.streams)

#: the detector outputs that may be requested like series variables
DETECTOR_SIGNALS: tuple[str, ...] = ("p45", "px")

DETECTOR_ATTRS: dict[str, dict[str, str]] = {
    "p45": {
        "units": "W",
        "long_name": "45-degree PBS output P45 = P+ - P- (docs/detection.md, Eqs. 13-15)",
    },
    "px": {
        "units": "W",
        "long_name": "split-detector output Px = right - left half (docs/detection.md, Eq. 18)",
    },
}


@dataclass(frozen=True)
class DetectorModel:
    """What the detector traces need: the particle and trap, the axial offset (m), the dipole
    model and the aperture kernels (``detection.detector_kernels``, computed once); with the
    quadratic-form route, ``forms[name] = (detector_quadratic_form, P at n = x in W)``; for a
    general rigid body, ``body_tensor`` = its body-frame effective polarizability A (3, 3),
    complex (C m^2/V), and the samples are quaternions (route "tensor")."""

    particle: object
    trap: object
    offset: float
    radiation_reaction: bool
    focal_field: str
    kernels: DetectorKernels
    forms: dict | None = None
    body_tensor: np.ndarray | None = None

    @property
    def method(self) -> str:
        if self.body_tensor is not None:
            return "tensor"
        return "dipole" if self.forms is None else "quadratic_form"

    @property
    def sample_width(self) -> int:
        """Components of one orientation sample: 4 (quaternion, general body) or 3 (axis n)."""
        return 3 if self.body_tensor is None else 4


def detector_model(
    system: System | RigidSystem,
    *,
    offset: float | None = None,
    radiation_reaction: bool = True,
    focal_field: str = "paraxial",
    collection_na: float | None = None,
    method: str = "auto",
) -> DetectorModel:
    """The detector of ``system`` (defaults as ``detection.detector_signals``; ``offset`` (m)
    default: ``axial_offset_force_balance(particle, trap)``, for a general body
    ``axial_offset_force_balance_tensor``). ``method``: "dipole", "quadratic_form" (linear
    polarisation, paraxial field, the trap's NA) or "auto" (the quadratic form where it
    applies); a general body (:class:`~nanorotor.rigid_system.RigidSystem`) has the route
    "tensor" ("auto" or "tensor")."""
    from ..rigid_system import RigidSystem

    if method not in ("auto", "dipole", "quadratic_form", "tensor"):
        raise ValueError(
            f"method must be 'auto', 'dipole', 'quadratic_form' or 'tensor', got {method!r}"
        )
    particle, trap = system.particle, system.trap
    if isinstance(system, RigidSystem):
        if method not in ("auto", "tensor"):
            raise ValueError(f"a general body's traces take method 'tensor', got {method!r}")
        alpha = particle.polarizability_tensor
        z = axial_offset_force_balance_tensor(alpha, trap) if offset is None else float(offset)
        kern = detector_kernels(trap, offset=z, collection_na=collection_na)
        body = effective_polarizability_tensor(alpha, trap.wavelength, radiation_reaction)
        return DetectorModel(
            particle, trap, z, radiation_reaction, focal_field, kern, body_tensor=body
        )
    if method == "tensor":
        raise ValueError("method 'tensor' is the general body's; a symmetric top has 'dipole'")
    z = axial_offset_force_balance(particle, trap) if offset is None else float(offset)
    kern = detector_kernels(trap, offset=z, collection_na=collection_na)
    model = DetectorModel(particle, trap, z, radiation_reaction, focal_field, kern)
    form_applies = trap.ellipticity == 0.0 and focal_field == "paraxial" and collection_na is None
    if method == "quadratic_form" and not form_applies:
        raise ValueError(
            "the quadratic form needs linear polarisation, the paraxial field and the trap's NA"
        )
    if method == "dipole" or not form_applies:
        return model
    at_x = _signals(np.array([[1.0, 0.0, 0.0]]), model)
    forms = {}
    for detector, (name, _) in DETECTORS.items():
        form = detector_quadratic_form(
            detector, particle=particle, trap=trap, offset=z, radiation_reaction=radiation_reaction
        )
        forms[name] = (form, float(at_x[name][0]))
    return DetectorModel(particle, trap, z, radiation_reaction, focal_field, kern, forms)


def _signals(n: np.ndarray, model: DetectorModel) -> dict[str, np.ndarray]:
    """Signals (W) of axis samples n (..., 3), or quaternions (..., 4) of a general body, by
    the model's route."""
    if model.body_tensor is not None:
        R = rotation_matrix(n)
        alpha_lab = R @ model.body_tensor @ np.swapaxes(R, -1, -2)
        return detector_signals_from_polarizability(
            alpha_lab,
            trap=model.trap,
            offset=model.offset,
            focal_field=model.focal_field,
            kernels=model.kernels,
        )
    if model.forms is not None:
        return {
            name: p_x + detector_signal(n, form) / form[-1]
            for name, (form, p_x) in model.forms.items()
        }
    alpha, beta = angles_from_axis(n)
    p = induced_dipole(
        alpha,
        beta,
        particle=model.particle,
        trap=model.trap,
        offset=model.offset,
        radiation_reaction=model.radiation_reaction,
        focal_field=model.focal_field,
    )
    return signals_from_dipole(p, model.kernels)


def detector_traces(
    n: np.ndarray,
    model: DetectorModel,
    *,
    names: Iterable[str] = DETECTOR_SIGNALS,
    noise_psd: float | Mapping[str, float] = 0.0,
    sample_interval: float | None = None,
    seed: int | None = None,
    indices: Iterable[int] | None = None,
) -> dict[str, np.ndarray]:
    """Detector outputs (W), shape (N, S) each, for axis samples ``n`` (N, S, 3) (a general
    body's model: its quaternions (N, S, 4)).

    ``noise_psd``: one-sided white-noise PSD (W^2/Hz), one for both signals or per name; when
    positive, ``sample_interval`` (s), ``seed`` and the trajectory ``indices`` (default
    0 .. N-1) select the noise (see module doc).
    """
    names = tuple(names)
    unknown = set(names) - set(DETECTOR_SIGNALS)
    if unknown:
        raise ValueError(f"detector signals are {DETECTOR_SIGNALS}; got {sorted(unknown)}")
    n = np.asarray(n, dtype=np.float64)
    width = model.sample_width
    if n.ndim != 3 or n.shape[-1] != width:
        raise ValueError(f"n must be (trajectories, samples, {width}), got {n.shape}")
    psd = (
        {k: float(noise_psd.get(k, 0.0)) for k in names}
        if isinstance(noise_psd, Mapping)
        else dict.fromkeys(names, float(noise_psd))
    )
    if any(v < 0 or not math.isfinite(v) for v in psd.values()):
        raise ValueError(f"noise_psd must be finite and >= 0 W^2/Hz, got {noise_psd!r}")
    noisy = any(v > 0 for v in psd.values())
    if noisy and (sample_interval is None or seed is None):
        raise ValueError("detection noise needs sample_interval and seed")
    idx = np.arange(n.shape[0]) if indices is None else np.atleast_1d(np.asarray(indices))
    if len(idx) != n.shape[0]:
        raise ValueError(f"{len(idx)} indices for {n.shape[0]} trajectories")
    out = {k: np.empty(n.shape[:2]) for k in names}
    for i in range(n.shape[0]):  # one trajectory at a time: memory O(S), not O(N S)
        sig = _signals(n[i], model)
        for k in names:
            out[k][i] = sig[k]
        if noisy:
            draws = detector_generator(seed, int(idx[i])).standard_normal((2, n.shape[1]))
            for row, k in enumerate(DETECTOR_SIGNALS):
                if k in names and psd[k] > 0:
                    out[k][i] += math.sqrt(psd[k] / (2.0 * sample_interval)) * draws[row]
    return out
