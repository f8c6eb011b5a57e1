"""docs/detection.md's small-angle slope table and the paraxial-versus-exact focal field
comparison, by a second route: the aperture integrals done here by adaptive quadrature
(scipy.integrate.quad_vec over theta and over each half plane in phi) from the dipole far field
E = (k^2/(4 pi eps0)) e^{-i k z_d cos theta} [theta_hat (theta_hat.p) + phi_hat (phi_hat.p)]
and the collimated incident field -i E0 z_R g(theta) x_hat (the lens maps theta_hat to the
radial direction and keeps phi_hat; power per solid angle is power per lens area). No
detector kernel, grid or signal code of nanorotor.detection is used; the particle's
polarizabilities, E0, the Rayleigh range and the force-balance offsets are (each checked in
tests/test_detection.py or tests/test_noise.py)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import constants as sc
from scipy.integrate import quad, quad_vec

from nanorotor import detection as det
from nanorotor.particle import Dumbbell
from nanorotor.trap import Trap

PARTICLE = Dumbbell(radius=85e-9, density=2000.0, refractive_index=1.458)
TRAP = Trap(wavelength=1550e-9, power=0.5, numerical_aperture=0.45)
LAM, NA = 1550e-9, 0.45
K = 2 * math.pi / LAM
ZR = LAM / (math.pi * NA**2)  # w0 = lambda/(pi NA), z_R = pi w0^2/lambda
Z0 = sc.mu_0 * sc.c
E0 = TRAP.field_amplitude
C = K**2 / (4 * math.pi * sc.epsilon_0)


def _g(th: float) -> float:
    return math.exp(-(math.sin(th) ** 2) / NA**2) * math.sqrt(math.cos(th))


def _alphas(rr: bool) -> tuple[complex, complex]:
    """(alpha_x, alpha_z), with the radiation-reaction correction alpha/(1 - i k^3 alpha/(6 pi
    eps0)) (Draine 1988) when rr."""
    out = []
    for a in PARTICLE.polarizability:
        a = complex(a)
        out.append(a / (1 - 1j * K**3 * a / (6 * math.pi * sc.epsilon_0)) if rr else a)
    return out[0], out[1]


def _field_at(z: float, focal: str) -> complex:
    """Incident field on the axis: Eq. 10, or the focal field of the same far field."""
    if focal == "paraxial":
        u = z / ZR
        return (
            E0
            / math.sqrt(1 + u * u)
            * complex(math.cos(K * z - math.atan(u)), math.sin(K * z - math.atan(u)))
        )

    def part(th, f):
        return _g(th) * (1 + math.cos(th)) * f(K * z * math.cos(th)) * math.sin(th)

    re = quad(part, 0, math.pi / 2, args=(math.cos,), epsabs=0, epsrel=1e-12)[0]
    im = quad(part, 0, math.pi / 2, args=(math.sin,), epsabs=0, epsrel=1e-12)[0]
    return 0.5 * K * ZR * E0 * complex(re, im)


def _collimated(th, ph, p):
    """(E_x, E_y) behind the lens, per C of the far-field prefactor, for dipole p (3,)."""
    ct, st, cp, sp = math.cos(th), math.sin(th), math.cos(ph), math.sin(ph)
    t_hat = np.array([ct * cp, ct * sp, -st])
    f_hat = np.array([-sp, cp, 0.0])
    a, b = t_hat @ p, f_hat @ p
    return np.array([cp * a - sp * b, sp * a + cp * b])


def _slopes(offset: float, rr: bool, focal: str) -> dict[str, float]:
    """dP45/dp_y and dPx/dp_z (W per unit n_x n_y, n_x n_z) at n = x, homodyne and scattered
    parts: P45 = (1/Z0) int Re(E_x* E_y) dOmega, Px = (1/(2 Z0)) int sign(cos phi) |E|^2."""
    ax, az = _alphas(rr)
    E = _field_at(offset, focal)
    p0 = np.array([az * E, 0, 0])  # equilibrium dipole
    py = np.array([0, (az - ax) * E, 0])  # per unit n_x n_y
    pz = np.array([0, 0, (az - ax) * E])
    inc = -1j * E0 * ZR

    def integrand(th, ph):
        ph_ = np.exp(-1j * K * offset * math.cos(th)) * C
        e0, ey, ez = (ph_ * _collimated(th, ph, p) for p in (p0, py, pz))
        ei = inc * _g(th)
        sgn = 1.0 if math.cos(ph) > 0 else -1.0
        return math.sin(th) * np.array(
            [
                (np.conj(ei) * ey[1]).real,  # P45 homodyne (E_inc,y = 0)
                (np.conj(e0[0]) * ey[1] + np.conj(ey[0]) * e0[1]).real,  # P45 scattered
                sgn * (np.conj(ei) * ez[0]).real,  # Px homodyne: Re(E_inc* . E_sc)
                sgn * (np.conj(e0) @ ez).real,  # Px scattered: Re(E_0* . E_z), twice / 2
            ]
        )

    def over_phi(th):
        halves = [(-math.pi / 2, math.pi / 2), (math.pi / 2, 3 * math.pi / 2)]
        return sum(
            quad_vec(lambda ph: integrand(th, ph), a, b, epsabs=0, epsrel=1e-10)[0]
            for a, b in halves
        )

    v = quad_vec(over_phi, 0, math.asin(NA), epsabs=0, epsrel=1e-10)[0] / Z0
    return {"p45_hom": v[0], "p45": v[0] + v[1], "px_hom": v[2], "px": v[2] + v[3]}


ZD = det.axial_offset_force_balance(PARTICLE, TRAP)  # 0.1691 z_R, tested against Eq. 19
ZD_FORCE = det.axial_offset_dipole_force(PARTICLE, TRAP)  # 0.1561 z_R

#: docs/detection.md, "Measured values": (offset, rr, focal field, dP45/dp_y, dPx/dp_z) in W
TABLE = [
    (ZD, True, "paraxial", 4.019e-5, -4.985e-6),
    (ZD, False, "paraxial", 5.868e-5, -8.257e-6),
    (ZD, True, "angular_spectrum", 5.077e-5, -6.876e-6),
    (ZD_FORCE, True, "paraxial", 3.608e-5, -4.419e-6),
    (0.0, True, "paraxial", -1.633e-5, 2.850e-6),
    (0.0, False, "paraxial", 2.49e-6, -4.76e-7),
]


def test_offsets_are_the_documented_ones():
    assert ZD / ZR == pytest.approx(0.1691, abs=5e-5)
    assert ZD_FORCE / ZR == pytest.approx(0.1561, abs=5e-5)


@pytest.mark.parametrize("offset, rr, focal, s45, sx", TABLE)
def test_slope_table(offset, rr, focal, s45, sx):
    """Each row of the table to its printed digits (0.05 % for 4 digits, 0.5 % for 3), by the
    independent quadrature; and the first row's homodyne slopes (3.776e-5 W, -4.523e-6 W), whose
    |E_sc|^2 remainders are 6 % and 9 % of the totals (docs/detection.md)."""
    s = _slopes(offset, rr, focal)
    rel = 0.005 if abs(s45) < 1e-5 and offset == 0 and not rr else 5e-4
    assert s["p45"] == pytest.approx(s45, rel=rel)
    assert s["px"] == pytest.approx(sx, rel=rel)
    if offset == ZD and rr and focal == "paraxial":
        assert s["p45_hom"] == pytest.approx(3.776e-5, rel=5e-4)
        assert s["px_hom"] == pytest.approx(-4.523e-6, rel=5e-4)
        # |E_sc|^2 shares: 6 % (P45) and 9 % (Px; the docs said 10 % before this test)
        assert 1 - s["p45_hom"] / s["p45"] == pytest.approx(0.06, abs=0.005)
        assert 1 - s["px_hom"] / s["px"] == pytest.approx(0.09, abs=0.005)


def test_paraxial_phase_and_its_error_on_the_offset_signal():
    """docs/detection.md: at z_d = 0.169 z_R the phase of Eq. 10 is 1.5027 rad, that of the exact
    focal field of the same far field 1.4841 rad, "which is ~25 % of the offset signal". The
    phases by quadrature here; the paraxial slopes are below the exact-field ones by 21 % (P45)
    and 27 % (Px), which the docs now state (band 18-32 %: "~25 %")."""
    par = _field_at(ZD, "paraxial")
    ex = _field_at(ZD, "angular_spectrum")
    assert math.atan2(par.imag, par.real) == pytest.approx(1.5027, abs=1e-4)
    assert math.atan2(ex.imag, ex.real) == pytest.approx(1.4841, abs=1e-4)
    a = _slopes(ZD, True, "paraxial")
    b = _slopes(ZD, True, "angular_spectrum")
    d45, dx = 1 - a["p45"] / b["p45"], 1 - a["px"] / b["px"]
    assert 0.18 < d45 < 0.32 and 0.18 < dx < 0.32, (d45, dx)
