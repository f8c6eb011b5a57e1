"""Laser shot noise: photon-recoil torque diffusion (docs/noise.md, Sec. 2).

Shot noise (dipole limit, particle at the focus): with G_i = e_i x p - alpha (e_i x E),

    D_ij = (hbar k^3 / (24 pi eps0)) Re(G_i^* . G_j)

(lab frame); for the axis along x in E = E0 (cos th, i sin th, 0):
D_yy = K |da|^2 E0^2 cos^2 th, D_zz = K |da|^2 E0^2, D_xx = 0, K = hbar k^3 / (24 pi eps0),
da = alpha_z - alpha_x. Linear polarisation: D_yy = D_zz = (hbar^2 / 2) Gamma_sc |da / alpha_z|^2.
"""

from __future__ import annotations

import math

import numpy as np

from .. import constants as sc
from ..trap import Trap
from .gas import _unit_axis

# --------------------------------------------------------------------------------------------
# shot noise
# --------------------------------------------------------------------------------------------


def polarizability_tensor(particle, n) -> np.ndarray:
    """Lab-frame polarizability alpha = alpha_x (1 - n n) + alpha_z n n (C m^2/V, complex 3x3)."""
    n = _unit_axis(n)
    a_x, a_z = particle.polarizability
    nn = np.outer(n, n)
    return complex(a_x) * (np.eye(3) - nn) + complex(a_z) * nn


def field_vector(ellipticity: float, field_amplitude: float) -> np.ndarray:
    """E = E0 (cos th, i sin th, 0) (V/m, complex), paper Sec. IV B."""
    return field_amplitude * np.array(
        [math.cos(ellipticity), 1j * math.sin(ellipticity), 0.0], dtype=complex
    )


def effective_field_amplitude(particle, trap: Trap) -> float:
    """E0 (V/m) consistent with the trap depth the dynamics uses: sqrt(4 A / Re(alpha_z-alpha_x)).

    Equals ``trap.field_amplitude`` (from power and focus) unless the trap is specified by its
    libration frequency (``trap.angular_frequency``), as for the paper's omega = 2.19e6 rad/s;
    then E0^2 = 2 I_x omega^2 / Re(alpha_z - alpha_x).
    """
    da = particle.polarizability_anisotropy
    if trap.angular_frequency is None:
        return trap.field_amplitude
    A = trap.depth(da, particle.moment_of_inertia_perp)
    return math.sqrt(4.0 * A / da)


def _field(particle, trap: Trap, field_amplitude: float | None) -> float:
    e0 = effective_field_amplitude(particle, trap) if field_amplitude is None else field_amplitude
    if not (math.isfinite(e0) and e0 > 0):
        raise ValueError(f"field_amplitude must be positive (V/m), got {e0!r}")
    return float(e0)


def photon_scattering_rate(
    particle, trap: Trap, n=(1.0, 0.0, 0.0), *, field_amplitude: float | None = None
) -> float:
    """Gamma_sc = P_sc / (hbar w) = k^3 |p|^2 / (12 pi eps0 hbar) (photons/s), with the radiated
    power of a point dipole P_sc = c k^4 |p|^2 / (12 pi eps0) (Jackson, *Classical
    Electrodynamics*, 3rd ed., Eq. 9.24) and p = alpha(n) E."""
    k = 2.0 * math.pi / trap.wavelength
    E = field_vector(trap.ellipticity, _field(particle, trap, field_amplitude))
    p = polarizability_tensor(particle, n) @ E
    return k**3 * float(np.vdot(p, p).real) / (12.0 * math.pi * sc.epsilon_0 * sc.hbar)


def shot_noise_diffusion(
    particle, trap: Trap, n=(1.0, 0.0, 0.0), *, field_amplitude: float | None = None
) -> np.ndarray:
    """Lab-frame shot-noise angular-momentum diffusion matrix D (kg^2 m^4 s^-3),
    <dL_i dL_j> = 2 D_ij dt, for symmetry axis n and E = E0 (cos th, i sin th, 0).

    Derivation (docs/noise.md Sec. 2): Rayleigh scattering of a photon into direction k and
    polarisation eps is a quantum jump with amplitude proportional to eps^* . p(Omega), p =
    alpha(Omega) E, a function of the orientation Omega only (dipole at the centre of mass).
    Since [L_i, f(Omega)] = -i hbar d_i f with d_i the generator of rotations about lab axis i,
    the Lindblad dissipator gives d<L_i L_j>/dt = hbar^2 sum_jumps Re(d_i J^* d_j J)
    (Papendell, Stickler & Hornberger, New J. Phys. 19, 122001 (2017); Stickler et al.,
    Phys. Rev. A 94, 033818 (2016)). Rotating the particle by phi about e_i changes
    alpha -> R alpha R^T, so d_i p = G_i = e_i x (alpha E) - alpha (e_i x E): the first term
    rotates the scattered dipole (angular momentum of the emitted photon), the second the
    incident polarisation (of the absorbed photon). Summing over directions/polarisations with
    the dipole pattern, sum |eps^*.a|^2 -> Gamma_sc |a|^2 / |p|^2, hence

        D_ij = (hbar^2 / 2) (k^3 / (12 pi eps0 hbar)) Re(G_i^* . G_j)
             = (hbar k^3 / (24 pi eps0)) Re(G_i^* . G_j).

    Properties: D = 0 for isotropic alpha; n . D . n = 0 (no spin diffusion for a symmetric top
    in the dipole limit); at n = x, linear polarisation, D_yy = D_zz = (hbar^2/2) Gamma_sc
    |(alpha_z - alpha_x)/alpha_z|^2 -- each scattered photon kicks hbar^2 (da/alpha_z)^2 in
    mean square about each short axis (cf. Zhong & Robicheaux, Phys. Rev. A 95, 053421 (2017);
    Seberson & Robicheaux, Phys. Rev. A 102, 033505 (2020)). Absorption and the deterministic
    radiation torque (elliptical light) are not part of D.

    ``field_amplitude`` defaults to :func:`effective_field_amplitude`.
    """
    n = _unit_axis(n)
    k = 2.0 * math.pi / trap.wavelength
    E = field_vector(trap.ellipticity, _field(particle, trap, field_amplitude))
    alpha = polarizability_tensor(particle, n)
    p = alpha @ E
    G = np.array([np.cross(e, p) - alpha @ np.cross(e, E) for e in np.eye(3)])  # (3 axes, 3)
    D = (np.conj(G) @ G.T).real
    return sc.hbar * k**3 / (24.0 * math.pi * sc.epsilon_0) * 0.5 * (D + D.T)


def scattering_torque(
    particle, trap: Trap, n=(1.0, 0.0, 0.0), *, field_amplitude: float | None = None
) -> np.ndarray:
    """Mean lab-frame torque (N m) carried by the scattered photons (the drift term of the same
    master equation): tau_j = (k^3 / (12 pi eps0)) Im(p^* . G_j). Zero for linear polarisation
    and for isotropic alpha; at n = x with elliptical light tau = (k^3 |da|^2 E0^2 / (12 pi
    eps0)) sin th cos th z (for real alpha) -- a small static tilt of the axis towards y, not
    included in the paper's model. Absorption torques (Im alpha) are not included."""
    n = _unit_axis(n)
    k = 2.0 * math.pi / trap.wavelength
    E = field_vector(trap.ellipticity, _field(particle, trap, field_amplitude))
    alpha = polarizability_tensor(particle, n)
    p = alpha @ E
    G = np.array([np.cross(e, p) - alpha @ np.cross(e, E) for e in np.eye(3)])
    return k**3 / (12.0 * math.pi * sc.epsilon_0) * (G @ np.conj(p)).imag


def shot_noise_heating_rate(particle, trap: Trap, *, field_amplitude: float | None = None) -> float:
    """d<eps>/dt (K/s) at the equilibrium orientation n = x (the polarisation axis), where
    eps = (kinetic + potential energy of the libration - U_min) / k_B as in the paper.

    Only kinetic energy is kicked: d<E>/dt = sum_i D_ii / I_i = (D_yy + D_zz) / I_x (D_xx = 0:
    the spin about n is not kicked). With D_yy = K |da|^2 E0^2 cos^2 th, D_zz = K |da|^2 E0^2,
    K = hbar k^3 / (24 pi eps0):

        d<eps>/dt = hbar k^3 |alpha_z - alpha_x|^2 E0^2 (1 + cos^2 th) / (24 pi eps0 I_x k_B).
    """
    D = shot_noise_diffusion(particle, trap, (1.0, 0.0, 0.0), field_amplitude=field_amplitude)
    return (D[1, 1] + D[2, 2]) / (particle.moment_of_inertia_perp * sc.k)


def shot_noise_phonon_rates(
    particle, trap: Trap, *, field_amplitude: float | None = None
) -> tuple[float, float]:
    """(dn_xi/dt, dn_eta/dt) (quanta/s) of the two libration modes at n = x.

    The kick about z (D_zz) drives n_y, the xi mode (omega_xi = omega sqrt(cos 2 th)); the kick
    about y (D_yy) drives n_z, the eta mode (omega_eta = omega cos th); dn/dt = D / (I_x hbar
    omega_mode). The gyroscopic coupling omega_c (spin) is neglected. omega is the trap's
    libration frequency (from ``trap.angular_frequency`` if set).
    """
    I = particle.moment_of_inertia_perp
    A = trap.depth(particle.polarizability_anisotropy, I)
    w = math.sqrt(2.0 * A / I)
    th = trap.ellipticity
    w_xi, w_eta = w * math.sqrt(math.cos(2.0 * th)), w * math.cos(th)
    D = shot_noise_diffusion(particle, trap, (1.0, 0.0, 0.0), field_amplitude=field_amplitude)
    return D[2, 2] / (I * sc.hbar * w_xi), D[1, 1] / (I * sc.hbar * w_eta)
