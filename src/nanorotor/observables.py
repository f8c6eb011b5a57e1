"""Observables of sampled trajectories: energy, angles, tip, dipole components, clip counts.

Energy and clip count come from one compiled pass (integrators.samples); the numpy formulas of
nanorotor.state / nanorotor.feedback are the second route they are tested against."""

from __future__ import annotations

import numpy as np

from .feedback import SIGNAL_CODES
from .integrators.samples import energy_and_clips
from .state import angles_from_axis, dipole_components, tip_coordinates
from .system import System

__all__ = ["observables", "VARIABLE_ATTRS"]

VARIABLE_ATTRS: dict[str, dict[str, str]] = {
    "alpha": {"units": "rad", "long_name": "Euler angle alpha (z-y'-z''), in (-pi, pi]"},
    "beta": {"units": "rad", "long_name": "Euler angle beta, in [0, pi]"},
    "energy": {
        "units": "K",
        "long_name": "epsilon = (E - I_z omega3^2/2 - U_min)/k_B, the four cooled DOF",
    },
    "p_y": {"units": "1", "long_name": "p_y / (E0 (alpha_z - alpha_x)) = n_x n_y (Eq. 3)"},
    "p_z": {"units": "1", "long_name": "p_z / (E0 (alpha_z - alpha_x)) = n_x n_z (Eq. 3)"},
    "tip_y": {"units": "1", "long_name": "tip Y/2R = sin(beta) sin(alpha)"},
    "tip_z": {"units": "1", "long_name": "tip Z/2R = cos(beta)"},
    "omega3": {"units": "rad/s", "long_name": "spin rate about the symmetry axis (conserved)"},
    "clip_count": {
        "units": "1",
        "long_name": "number of samples at which 1 + chi R^2 q q' < 0 (m clipped to 0)",
    },
}


def observables(
    n: np.ndarray, L: np.ndarray, system: System, times: np.ndarray, variables=None
) -> dict[str, np.ndarray]:
    """Per-sample observables of (n, L) samples (N, S, 3) at ``times`` (S,)."""
    names = (
        set(variables)
        if variables is not None
        else {"alpha", "beta", "energy", "p_y", "p_z", "tip_y", "tip_z"}
    )
    out: dict[str, np.ndarray] = {}
    if names & {"alpha", "beta"}:
        a, b = angles_from_axis(n)
        if "alpha" in names:
            out["alpha"] = a
        if "beta" in names:
            out["beta"] = b
    fb = system.feedback
    energy, clips = energy_and_clips(
        n,
        L,
        inertia_perp=system.inertia_perp,
        depth=system.depth,
        ellipticity=system.ellipticity,
        signal_code=SIGNAL_CODES[fb.signal] if fb.active else 0,
        detector_form=fb.detector_form if fb.active else None,
        chi_r2=fb.strength_at(times) * system.feedback_length**2 if fb.active else None,
    )
    if "energy" in names:
        out["energy"] = energy
    if names & {"p_y", "p_z"}:
        py, pz = dipole_components(n)
        if "p_y" in names:
            out["p_y"] = py
        if "p_z" in names:
            out["p_z"] = pz
    if names & {"tip_y", "tip_z"}:
        ty, tz = tip_coordinates(n)
        if "tip_y" in names:
            out["tip_y"] = ty
        if "tip_z" in names:
            out["tip_z"] = tz
    out["omega3"] = np.sum(L[:, 0] * n[:, 0], axis=-1) / system.inertia_axial
    out["clip_count"] = clips
    return out
