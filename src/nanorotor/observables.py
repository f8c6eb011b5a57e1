"""Observables of sampled trajectories: energy, angles, tip, dipole components, clip counts.

Energy and clip count come from one compiled pass (integrators.samples); the numpy formulas of
nanorotor.state / nanorotor.feedback are the second route they are tested against."""

from __future__ import annotations

import numpy as np

from .integrators.samples import energy_and_clips
from .state import angles_from_axis, dipole_components, tip_coordinates
from .system import System
from .variables import SERIES_VARIABLES, SYMMETRIC_TOP_VARIABLES, VARIABLE_ATTRS

__all__ = ["observables", "VARIABLE_ATTRS"]  # VARIABLE_ATTRS: see nanorotor.variables


def axis_observables(n: np.ndarray, names) -> dict[str, np.ndarray]:
    """The variables of the axis n (N, S, 3) alone, those of ``names``: alpha, beta (its polar
    angles), p_y = n_x n_y, p_z = n_x n_z, tip_y = n_y, tip_z = n_z."""
    out: dict[str, np.ndarray] = {}
    pairs = (
        (("alpha", "beta"), angles_from_axis),
        (("p_y", "p_z"), dipole_components),
        (("tip_y", "tip_z"), tip_coordinates),
    )
    for keys, formula in pairs:
        if set(keys) & set(names):
            for key, value in zip(keys, formula(n), strict=True):
                if key in names:
                    out[key] = value
    return out


def observables(
    n: np.ndarray, L: np.ndarray, system: System, times: np.ndarray, variables=None
) -> dict[str, np.ndarray]:
    """Per-sample observables of (n, L) samples (N, S, 3) at ``times`` (S,)."""
    names = set(variables) if variables is not None else set(SYMMETRIC_TOP_VARIABLES)
    out = axis_observables(n, names)
    fb = system.feedback
    energy, clips = energy_and_clips(
        n,
        L,
        inertia_perp=system.inertia_perp,
        depth=system.depth,
        ellipticity=system.ellipticity,
        signal=fb.kernel_signal,
        chi_r2=fb.strength_at(times) * system.feedback_length**2 if fb.active else None,
    )
    if "energy" in names:
        out["energy"] = energy
    out["omega3"] = np.sum(L[:, 0] * n[:, 0], axis=-1) / system.inertia_axial
    out["clip_count"] = clips
    return out


def rigid_observables(
    q: np.ndarray,
    pi: np.ndarray,
    system,
    times: np.ndarray,
    variables=None,
    loop: np.ndarray | None = None,
    com: np.ndarray | None = None,
) -> dict[str, np.ndarray]:
    """Per-sample observables of a general body's (q, pi) samples (N, S, 4), (N, S, 3).

    The symmetric top's variables are defined through the long axis n = R e1 (e1 the axis of
    the largest polarizability): alpha, beta its polar angles, p_y = n_x n_y, p_z = n_x n_z,
    tip_y = n_y, tip_z = n_z; energy is eps of Eq. (R7) (docs/rigid_body.md); ``quaternion``
    the orientation (w, x, y, z); ``mode_energy`` the small-angle energies of the librations
    about lab x, y, z (K) and ``occupation`` their phonons E_k/(hbar omega_k) - 1/2 (NaN for a
    free axis; docs/modes.md). Over trajectory: ``omega3`` the initial body angular velocity
    along e1 (conserved only for a symmetric top about e1) and ``clip_count`` the samples at
    which 1 + chi R_f^2 q q' < 0 (m clipped to 0; q q' the loop's measured signal, ideal or
    the detector's). ``loop`` (N, S, 9): a measured loop's record, estimated angles and rates
    per mode (nanorotor.integrators.rigid_kernel), for ``record``, ``estimate`` and
    ``estimate_rate`` (docs/feedback.md). ``com`` (N, S, 6): the centre of mass's position and
    velocity in the Gaussian focus (system.focus), for ``position``, ``velocity`` and
    ``com_energy`` (nanorotor.focus.FocusMotion.energy)."""
    from .models import rigid

    names = set(variables) if variables is not None else set(SERIES_VARIABLES)
    rotor, fb = system.rotor, system.feedback
    R = rigid.rotation_matrix(q)
    n, _ = rigid.axes(rotor, R)
    out = axis_observables(n, names)
    if "energy" in names:
        out["energy"] = rigid.energy(rotor, q, pi)
    if "quaternion" in names:
        out["quaternion"] = np.ascontiguousarray(q)
    if "mode_energy" in names:
        out["mode_energy"] = rigid.mode_energies(rotor, q, pi)
    if "occupation" in names:  # from the same mode energies (docs/modes.md Eq. M3)
        from .modes import occupation_from_energy

        energy = out["mode_energy"] if "mode_energy" in out else rigid.mode_energies(rotor, q, pi)
        out["occupation"] = occupation_from_energy(energy, rigid.libration_modes(rotor)[0])
    for j, name in enumerate(("record", "estimate", "estimate_rate")):
        if name in names and loop is not None:
            out[name] = np.ascontiguousarray(loop[:, :, 3 * j : 3 * j + 3])
    if com is not None:
        if "position" in names:
            out["position"] = np.ascontiguousarray(com[:, :, :3])
        if "velocity" in names:
            out["velocity"] = np.ascontiguousarray(com[:, :, 3:])
        if "com_energy" in names:
            out["com_energy"] = system.focus.energy(com)
    out["omega3"] = (pi[:, 0] / rotor.inertia) @ rotor.long_axis
    if fb.active:
        chi = fb.strength_at(times)
        if fb.detector != "ideal":  # the calibrated detector's q q' = (h / I) . pi (Eq. D4)
            from .feedback.rigid_detector import rigid_detector_signal

            c0 = rigid_detector_signal(R, np.array(fb.detector_form))[1] / rotor.inertia
        else:
            c0 = rigid.product_vector(rotor, R, fb.signal)
        s = 1.0 + chi[None, :] * rotor.feedback_length**2 * np.sum(c0 * pi, axis=-1)
        out["clip_count"] = np.sum(s < 0.0, axis=1).astype(np.int64)
    else:
        out["clip_count"] = np.zeros(q.shape[0], dtype=np.int64)
    return out
