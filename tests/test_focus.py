"""The Gaussian focus and the six degrees of freedom (nanorotor.focus, issue 25, theory only).

Every claim by a second route: the beam against Eq. (10) of detection.py, the textbook form
and the paraxial wave equation; derivatives against central differences; the scattering force
against the full time-averaged dipole force 1/2 Re(p_j^* grad E_j) and the optical theorem; the
equilibrium against detection.axial_offset_dipole_force and the Appendix B estimate; the 6x6
theory against closed forms, finite differences of U and models.rigid's rotation-only theory.
Tolerances are stated at each assertion (central differences with step h: O(h^2) relative).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy import constants as sc
from scipy.integrate import simpson
from scipy.spatial.transform import Rotation

from nanorotor import detection as det
from nanorotor import focus as fc
from nanorotor.config import load_config
from nanorotor.models import rigid as rg
from nanorotor.particle import Dumbbell
from nanorotor.system import System
from nanorotor.trap import Trap

EX = rg.EXAMPLE_BODY
#: the issue-13 example body with a mass (a ~10 fg silica particle) and its field
EXAMPLE = fc.FocusBody(1.0e-17, EX["moments_of_inertia"], EX["polarizability"], 300e-9)
EXAMPLE_TRAP = Trap(ellipticity=EX["ellipticity"], electric_field=EX["field_amplitude"])
PAPER_TRAP = Trap()  # 1550 nm, 0.5 W, NA 0.45, linear x
DUMBBELL = Dumbbell(85e-9, 2000.0, 1.458)


def _tilted(body: fc.FocusBody, rotvec) -> fc.FocusBody:
    """The body with its polarizability axes turned away from its inertia axes."""
    Q = Rotation.from_rotvec(rotvec).as_matrix()
    return fc.FocusBody(body.mass, body.moments_of_inertia, Q @ body.alpha @ Q.T, body.extent)


def _fd_hessian(fun, x0, steps):
    """Central-difference Hessian of a scalar function (O(h^2))."""
    n = len(x0)
    H = np.zeros((n, n))

    def at(i, si, j, sj):
        x = np.array(x0, dtype=float)
        x[i] += si * steps[i]
        x[j] += sj * steps[j]
        return fun(x)

    for i in range(n):
        for j in range(n):
            quad = at(i, 1, j, 1) - at(i, 1, j, -1) - at(i, -1, j, 1) + at(i, -1, j, -1)
            H[i, j] = quad / (4 * steps[i] * steps[j])
    return H


def _u6(body, trap, R):
    """U as a function of q = (x, y, z, phi) about orientation R."""
    return lambda q: float(fc.potential(q[:3], fc.small_rotation_matrix(q[3:]) @ R, body, trap))


# ----------------------------------------------------------------------------- the beam (F1, F2)
def test_field_on_axis_is_eq10_and_off_axis_is_the_textbook_beam(rng):
    """On the axis E = detection.incident_field_on_axis * polarization_vector (1e-14); off it
    E0 w0/w exp(-rho^2/w^2) exp(i(kz + k rho^2/(2R) - psi)) e (1e-12)."""
    trap = Trap(ellipticity=0.3)
    zr, w0, k = det.rayleigh_range(trap), trap.waist, 2 * math.pi / trap.wavelength
    z = np.linspace(-3, 3, 13) * zr
    r = np.stack([0 * z, 0 * z, z], axis=-1)
    ref = det.incident_field_on_axis(z, trap)[:, None] * det.polarization_vector(0.3)
    np.testing.assert_allclose(fc.gaussian_beam_field(r, trap), ref, rtol=1e-14, atol=0)
    r = rng.normal(size=(50, 3)) * np.array([w0, w0, zr])
    x, y, z = r.T
    w = w0 * np.sqrt(1 + (z / zr) ** 2)
    Rc = z * (1 + (zr / z) ** 2)
    text = (
        w0
        / w
        * np.exp(-(x**2 + y**2) / w**2)
        * np.exp(1j * (k * z + k * (x**2 + y**2) / (2 * Rc) - np.arctan(z / zr)))
    )
    np.testing.assert_allclose(fc.beam_amplitude(r, trap), text, rtol=1e-12)


def test_field_carries_the_trap_power():
    """int I dA over a transverse plane = P (the E0 of trap.field_amplitude; Simpson, 1e-10)."""
    trap = PAPER_TRAP
    w0, zr = trap.waist, det.rayleigh_range(trap)
    for z in (0.0, 0.7 * zr):
        rho = np.linspace(0, 8 * w0 * math.sqrt(1 + (z / zr) ** 2), 20001)
        r = np.stack([rho, 0 * rho, z + 0 * rho], axis=-1)
        intensity = (
            0.5 * sc.c * sc.epsilon_0 * np.sum(np.abs(fc.gaussian_beam_field(r, trap)) ** 2, -1)
        )
        power = simpson(2 * math.pi * rho * intensity, x=rho)
        assert power == pytest.approx(trap.power, rel=1e-10)


def test_envelope_obeys_the_paraxial_wave_equation(rng):
    """psi = A e^{-ikz}: lap_perp psi + 2ik d_z psi = 0, from the analytic L and H (1e-12 of
    the terms)."""
    trap = EXAMPLE_TRAP
    k = 2 * math.pi / trap.wavelength
    r = rng.normal(size=(40, 3)) * np.array([trap.waist, trap.waist, det.rayleigh_range(trap)])
    L, H = fc.beam_log_gradient(r, trap), fc.beam_log_hessian(r, trap)
    lap = H[:, 0, 0] + H[:, 1, 1] + L[:, 0] ** 2 + L[:, 1] ** 2
    dz = L[:, 2] - 1j * k
    scale = np.abs(lap) + np.abs(2 * k * dz)
    assert np.max(np.abs(lap + 2j * k * dz) / scale) < 1e-12


def test_field_gradient_and_hessians_against_central_differences(rng):
    """grad E, grad g, grad grad g, grad grad ln A: analytic vs central differences (h = 1e-5
    w0, z_R): 1e-7 relative to the largest entry."""
    trap = EXAMPLE_TRAP
    scale = np.array([trap.waist, trap.waist, det.rayleigh_range(trap)])
    for _ in range(5):
        r0 = rng.normal(size=3) * scale * 0.8
        dE = np.zeros((3, 3), complex)
        dg = np.zeros(3)
        ddg = np.zeros((3, 3))
        dL = np.zeros((3, 3), complex)
        for i in range(3):
            h = np.zeros(3)
            h[i] = 1e-5 * scale[i]
            dE[i] = (
                fc.gaussian_beam_field(r0 + h, trap) - fc.gaussian_beam_field(r0 - h, trap)
            ) / (2 * h[i])
            dg[i] = (fc.intensity_profile(r0 + h, trap) - fc.intensity_profile(r0 - h, trap)) / (
                2 * h[i]
            )
            ddg[i] = (
                fc.intensity_profile_gradient(r0 + h, trap)
                - fc.intensity_profile_gradient(r0 - h, trap)
            ) / (2 * h[i])
            dL[i] = (fc.beam_log_gradient(r0 + h, trap) - fc.beam_log_gradient(r0 - h, trap)) / (
                2 * h[i]
            )
        for fd, an in (
            (dE, fc.gaussian_beam_gradient(r0, trap)),
            (dg, fc.intensity_profile_gradient(r0, trap)),
            (ddg, fc.intensity_profile_hessian(r0, trap)),
            (dL, fc.beam_log_hessian(r0, trap)),
        ):
            assert np.max(np.abs(fd - an)) < 1e-7 * np.max(np.abs(an))


def test_phase_gradient_on_axis_is_the_gouy_reduced_wavenumber():
    """Im L on the axis = (0, 0, k - 1/(z_R (1+u^2))) (1e-14), as axial_offset_dipole_force."""
    trap = PAPER_TRAP
    zr, k = det.rayleigh_range(trap), 2 * math.pi / trap.wavelength
    u = np.linspace(-2, 2, 9)
    r = np.stack([0 * u, 0 * u, u * zr], axis=-1)
    ref = np.stack([0 * u, 0 * u, k - 1 / (zr * (1 + u**2))], axis=-1)
    np.testing.assert_allclose(fc.phase_gradient(r, trap), ref, rtol=1e-14, atol=0)


# ----------------------------------------------------------------------------- potential, forces
def test_potential_factorises_and_is_the_rotation_only_potential_at_the_focus(rng):
    """-1/4 Re(E^* alpha_lab E) = g(r) U_rot(R) (1e-13) and U(0, R) = models.rigid.potential
    (1e-13) for random positions and orientations."""
    body, trap = _tilted(EXAMPLE, [0.3, -0.2, 0.5]), EXAMPLE_TRAP
    R = Rotation.random(20, random_state=1).as_matrix()
    r = rng.normal(size=(20, 3)) * trap.waist
    U = fc.potential(r, R, body, trap)
    np.testing.assert_allclose(
        U, fc.intensity_profile(r, trap) * fc.rotational_potential(body, R, trap), rtol=1e-13
    )
    np.testing.assert_allclose(
        fc.potential(np.zeros(3), R, body, trap), rg.potential(body.rotor(trap), R), rtol=1e-13
    )


def test_gradient_force_and_torque_are_minus_the_derivatives_of_u(rng):
    """F_grad = -grad U and tau = -dU/dphi (central differences, 1e-7 relative); at the focus
    tau = models.rigid.lab_torque (1e-13)."""
    body, trap = _tilted(EXAMPLE, [0.3, -0.2, 0.5]), EXAMPLE_TRAP
    scale = np.array([trap.waist, trap.waist, det.rayleigh_range(trap)])
    for R in Rotation.random(4, random_state=2).as_matrix():
        r0 = rng.normal(size=3) * scale * 0.5
        u6 = _u6(body, trap, R)
        q0 = np.concatenate([r0, np.zeros(3)])
        steps = np.concatenate([1e-5 * scale, 1e-5 * np.ones(3)])
        grad = np.array(
            [
                (u6(q0 + steps[i] * np.eye(6)[i]) - u6(q0 - steps[i] * np.eye(6)[i]))
                / (2 * steps[i])
                for i in range(6)
            ]
        )
        F, tau = fc.gradient_force(r0, R, body, trap), fc.torque(r0, R, body, trap)
        assert np.max(np.abs(F + grad[:3])) < 1e-7 * np.max(np.abs(F))
        assert np.max(np.abs(tau + grad[3:])) < 1e-7 * np.max(np.abs(tau))
        np.testing.assert_allclose(
            fc.torque(np.zeros(3), R, body, trap),
            rg.lab_torque(body.rotor(trap), R),
            rtol=1e-13,
            atol=1e-13 * np.max(np.abs(tau)),
        )


def test_scattering_force_is_the_im_alpha_part_of_the_full_dipole_force(rng):
    """F_scat = 1/2 Re(p_j^* grad E_j) - 1/4 Re(a_eff) grad |E|^2 with p = alpha_eff E (the
    radiation-reaction tensor of detection.py), a_eff = e^dagger alpha_eff e: 1e-10."""
    body, trap = _tilted(EXAMPLE, [0.3, -0.2, 0.5]), EXAMPLE_TRAP
    scale = np.array([trap.waist, trap.waist, det.rayleigh_range(trap)])
    e = det.polarization_vector(trap.ellipticity)
    for R in Rotation.random(4, random_state=3).as_matrix():
        r0 = rng.normal(size=3) * scale * 0.5
        a_eff = R @ det.effective_polarizability_tensor(body.alpha, trap.wavelength) @ R.T
        E = fc.gaussian_beam_field(r0, trap)
        dE = fc.gaussian_beam_gradient(r0, trap)
        full = 0.5 * np.real(np.einsum("j,ij->i", np.conj(a_eff @ E), dE))
        grad_e2 = trap.field_amplitude**2 * fc.intensity_profile_gradient(r0, trap)
        cons = 0.25 * np.real(np.conj(e) @ a_eff @ e) * grad_e2
        F = fc.scattering_force(r0, R, body, trap, radiation_reaction=True)
        assert np.max(np.abs(F - (full - cons))) < 1e-10 * np.max(np.abs(F))


def test_cross_section_obeys_the_optical_theorem_and_the_dipole_power():
    """sigma = k^4|p|^2/(6 pi eps0^2 |E|^2) equals sigma_ext = k Im(a_eff)/eps0 with radiation
    reaction (1e-12) and the dipole's radiated power / I (detection.dipole_scattered_power,
    1e-12); without, k^4 |alpha_lab e|^2/(6 pi eps0^2) (1e-12)."""
    body, trap = _tilted(EXAMPLE, [0.3, -0.2, 0.5]), EXAMPLE_TRAP
    k = 2 * math.pi / trap.wavelength
    e = det.polarization_vector(trap.ellipticity)
    for R in Rotation.random(3, random_state=4).as_matrix():
        a_eff = R @ det.effective_polarizability_tensor(body.alpha, trap.wavelength) @ R.T
        sigma = fc.scattering_cross_section(body, R, trap, radiation_reaction=True)
        assert sigma == pytest.approx(k * np.imag(np.conj(e) @ a_eff @ e) / sc.epsilon_0, rel=1e-12)
        E = fc.gaussian_beam_field(np.array([0.1, 0.2, 0.3]) * trap.waist, trap)
        intensity = 0.5 * sc.c * sc.epsilon_0 * np.sum(np.abs(E) ** 2)
        power = det.dipole_scattered_power(a_eff @ E, trap.wavelength)
        assert sigma == pytest.approx(power / intensity, rel=1e-12)
        # without radiation reaction: the Rayleigh sigma of the real alpha_lab
        raw = fc.scattering_cross_section(body, R, trap)
        p_raw = R @ body.alpha @ R.T @ e
        assert raw == pytest.approx(
            k**4 * np.sum(np.abs(p_raw) ** 2) / (6 * math.pi * sc.epsilon_0**2), rel=1e-12
        )


def test_scattering_jacobian_against_central_differences(rng):
    """dF_scat/d(r, phi): analytic vs central differences (h = 1e-5 w0, z_R, rad), 1e-7."""
    body, trap = _tilted(EXAMPLE, [0.3, -0.2, 0.5]), EXAMPLE_TRAP
    scale = np.array([trap.waist, trap.waist, det.rayleigh_range(trap)])
    R = Rotation.random(1, random_state=5).as_matrix()[0]
    r0 = rng.normal(size=3) * scale * 0.5
    J = fc.scattering_jacobian(r0, R, body, trap)
    fd = np.zeros((3, 6))
    for j in range(3):
        h = np.zeros(3)
        h[j] = 1e-5 * scale[j]
        fd[:, j] = (
            fc.scattering_force(r0 + h, R, body, trap) - fc.scattering_force(r0 - h, R, body, trap)
        ) / (2 * h[j])
        p = np.zeros(3)
        p[j] = 1e-5
        fd[:, 3 + j] = (
            fc.scattering_force(r0, fc.small_rotation_matrix(p) @ R, body, trap)
            - fc.scattering_force(r0, fc.small_rotation_matrix(-p) @ R, body, trap)
        ) / 2e-5
    assert np.max(np.abs(J[:, :3] - fd[:, :3])) < 1e-7 * np.max(np.abs(J[:, :3]))
    assert np.max(np.abs(J[:, 3:] - fd[:, 3:])) < 1e-7 * np.max(np.abs(J[:, 3:]))
    # at the orientational equilibrium the orientation derivative vanishes (F9)
    R0 = fc.orientational_equilibrium(body, trap)
    Jr = fc.scattering_jacobian(r0, R0, body, trap)
    assert np.max(np.abs(Jr[:, 3:])) < 1e-12 * np.max(np.abs(J[:, 3:]))


# ----------------------------------------------------------------------------- equilibrium (F7)
def test_axial_offset_matches_the_dipole_force_of_detection():
    """The paper's dumbbell: z_d (default, no radiation reaction in sigma) equals
    detection.axial_offset_dipole_force (the full radiation-reaction force, whose
    Im(a_eff)/Re(a_eff) is the raw k^3 a/(6 pi eps0)) to 1e-12. With radiation_reaction=True
    (alpha_eff in sigma alone) it differs by ~x^2 = 2.7e-4: with h(u) = u/((1+u^2)(k z_R -
    1/(1+u^2))) = Im(a)/Re(a), h(u_rr)/h(u) = Re(a_eff)/a = 1/(1+x^2) exactly (1e-9)."""
    trap = PAPER_TRAP
    zr, k = det.rayleigh_range(trap), 2 * math.pi / trap.wavelength
    x, y, z = fc.equilibrium_offset(DUMBBELL, trap)
    assert x == 0.0 and y == 0.0
    z_det = det.axial_offset_dipole_force(DUMBBELL, trap)
    assert z == pytest.approx(z_det, rel=1e-12)
    z_rr = fc.equilibrium_offset(DUMBBELL, trap, radiation_reaction=True)[2]
    assert z_rr == pytest.approx(z_det, rel=1e-3) and z_rr < z_det

    def h(u):
        return u / ((1 + u**2) * (k * zr - 1 / (1 + u**2)))

    a = complex(DUMBBELL.polarizability[1]).real
    a_eff = det.radiation_reaction_polarizability(a, trap.wavelength)
    assert h(z_rr / zr) / h(z / zr) == pytest.approx(a_eff.real / a, rel=1e-9)


@pytest.mark.parametrize("ellipticity", [0.0, 0.3])
def test_axial_offset_against_the_appendix_b_estimate(ellipticity):
    """Without radiation reaction (Appendix B's default, raw alpha in sigma and the stiffness):
    u_d = u_B (1 + u_d^2 - 1/(k z_R)) (1e-12), u_B = detection.axial_offset_force_balance_tensor
    / z_R; i.e. smaller than the estimate by the Gouy factor 1 - 1/(k z_R) = 1 - NA^2/2, up to
    u_d^2 (checked for the general example body and elliptical light)."""
    trap = Trap(ellipticity=ellipticity)
    body = _tilted(EXAMPLE, [0.3, -0.2, 0.5])
    zr, k = det.rayleigh_range(trap), 2 * math.pi / trap.wavelength
    assert 1 / (k * zr) == pytest.approx(trap.numerical_aperture**2 / 2, rel=1e-12)
    u_b = det.axial_offset_force_balance_tensor(body.alpha, trap) / zr
    u_d = fc.equilibrium_offset(body, trap, radiation_reaction=False)[2] / zr
    assert u_d == pytest.approx(u_b * (1 + u_d**2 - 1 / (k * zr)), rel=1e-12)
    assert abs(u_d / u_b - (1 - 1 / (k * zr))) <= u_d**2 * (1 + 1e-9)


def test_equilibrium_is_a_zero_of_the_force_and_gravity_shifts_it_by_mg_over_k():
    """r_eq zeroes the total force (1e-12 of the gradient-force scale); gravity along -z and
    along x shift it by m g / K (first order, 1e-3 relative; the anharmonic remainder is
    O(shift / z_R, w0))."""
    body, trap = fc.as_focus_body(DUMBBELL)[0], Trap(power=0.05)
    R0 = fc.orientational_equilibrium(body, trap)
    r0 = np.array(fc.equilibrium_offset(body, trap))
    K = fc.stiffness_matrix(r0, R0, body, trap)[:3, :3]
    fscale = K[2, 2] * det.rayleigh_range(trap)
    assert np.max(np.abs(fc.total_force(r0, R0, body, trap))) < 1e-12 * fscale
    g = 1e-2 * 9.81  # small enough that the shift is linear
    for gravity, axis in (((0, 0, -g), 2), ((g, 0, 0), 0)):
        r = np.array(fc.equilibrium_offset(body, trap, gravity=gravity))
        F = fc.total_force(r, R0, body, trap, gravity=gravity)
        assert np.max(np.abs(F)) < 1e-10 * fscale
        shift = (r - r0)[axis]
        assert shift == pytest.approx(body.mass * gravity[axis] / K[axis, axis], rel=1e-3)


def test_trapability_refusals():
    """ValueError naming the physics: scattering beyond the axial gradient force (a low-NA
    focus), a body larger than the waist, gravity beyond the transverse gradient force."""
    with pytest.raises(ValueError, match="scattering"):
        fc.equilibrium(DUMBBELL, Trap(numerical_aperture=0.1))
    big = fc.FocusBody(EXAMPLE.mass, EXAMPLE.moments_of_inertia, EXAMPLE.polarizability, 2e-6)
    with pytest.raises(ValueError, match="larger than the beam waist"):
        fc.com_frequencies(big, EXAMPLE_TRAP)
    with pytest.raises(ValueError, match="transverse"):
        fc.equilibrium(DUMBBELL, Trap(power=1e-6), gravity=(9.81, 0, 0))
    with pytest.raises(ValueError, match="trap"):
        fc.com_frequencies(DUMBBELL)  # a body alone carries no trap


# ----------------------------------------------------------------------------- 6x6 theory (F8)
def test_closed_forms_at_the_focus():
    """Point polarizability at the focus, linear x: m Omega_x^2 = m Omega_y^2 = a E0^2/w0^2,
    m Omega_z^2 = a E0^2/(2 z_R^2) (= detection's axial stiffness), a = e.alpha_lab.e; from the
    6x6 theory (1e-12), from a Taylor expansion of U by central differences (1e-6), and an
    isotropic sphere's a (Omega_x = Omega_y); h = 1e-4 w0, z_R."""
    trap = PAPER_TRAP
    zr, w0, e2 = det.rayleigh_range(trap), trap.waist, trap.field_amplitude**2
    body = fc.as_focus_body(DUMBBELL)[0]
    sphere = fc.FocusBody(body.mass, (1e-31,) * 3, np.eye(3) * 3.0e-32, 170e-9)
    for b in (body, sphere):
        a = b.alpha[2, 2] if b is body else b.alpha[0, 0]  # the long axis lies along x
        want = (
            math.sqrt(a * e2 / (b.mass * w0**2)),
            math.sqrt(a * e2 / (b.mass * w0**2)),
            math.sqrt(a * e2 / (2 * b.mass * zr**2)),
        )
        modes = fc.small_oscillations(b, trap, position=np.zeros(3), scattering=False)
        np.testing.assert_allclose(modes.com_frequencies, want, rtol=1e-12)
        np.testing.assert_allclose(fc.closed_form_com_frequencies(b, trap), want, rtol=1e-12)
        R0 = fc.orientational_equilibrium(b, trap)
        H = _fd_hessian(
            _u6(b, trap, R0), np.zeros(6), [1e-4 * w0, 1e-4 * w0, 1e-4 * zr, 1e-4, 1e-4, 1e-4]
        )
        np.testing.assert_allclose(np.sqrt(np.diag(H)[:3] / b.mass), want, rtol=1e-6)
    # detection.py's stiffness m Omega_z^2 = Re(alpha) E0^2 / (2 z_R^2) of _force_balance_offset
    a = complex(DUMBBELL.polarizability[1]).real
    wz = fc.small_oscillations(DUMBBELL, trap, position=np.zeros(3), scattering=False).frequencies[
        2
    ]
    assert body.mass * wz**2 == pytest.approx(a * e2 / (2 * zr**2), rel=1e-12)


def test_closed_forms_on_the_axis_and_the_librations_scaled_by_g():
    """At z on the axis (gradient force only): the COM closed forms of closed_form_com_frequencies
    (1e-12) and the librations = models.rigid.libration_frequencies * (1+u^2)^(-1/2) (1e-12)."""
    body, trap = EXAMPLE, EXAMPLE_TRAP
    zr = det.rayleigh_range(trap)
    w_rot = np.array(rg.libration_frequencies(body.rotor(trap)))
    for u in (0.1, 0.3, -0.5):
        modes = fc.small_oscillations(body, trap, position=[0, 0, u * zr], scattering=False)
        np.testing.assert_allclose(
            modes.com_frequencies, fc.closed_form_com_frequencies(body, trap, z=u * zr), rtol=1e-12
        )
        np.testing.assert_allclose(
            modes.libration_frequencies, w_rot / math.sqrt(1 + u**2), rtol=1e-12
        )


@pytest.mark.parametrize("where", ["focus", "offset", "tilted"])
def test_analytic_hessian_against_finite_differences(where):
    """Hess U (6x6) vs central differences of U(r, exp([phi]) R) (h = 1e-4 of w0, z_R, rad):
    each block within 1e-6 of its largest entry; at the focus, the offset equilibrium and a
    tilted body off the focus (where the coupling block is not zero)."""
    body, trap = _tilted(EXAMPLE, [0.3, -0.2, 0.5]), EXAMPLE_TRAP
    zr, w0 = det.rayleigh_range(trap), trap.waist
    R0 = fc.orientational_equilibrium(body, trap)
    r, R = {
        "focus": (np.zeros(3), R0),
        "offset": (np.array(fc.equilibrium_offset(body, trap)), R0),
        "tilted": (
            np.array([0.3 * w0, -0.2 * w0, 0.4 * zr]),
            fc.small_rotation_matrix([0.2, -0.3, 0.1]) @ R0,
        ),
    }[where]
    H = fc.potential_hessian(r, R, body, trap)
    fd = _fd_hessian(
        _u6(body, trap, R),
        np.concatenate([r, np.zeros(3)]),
        [1e-4 * w0, 1e-4 * w0, 1e-4 * zr, 1e-4, 1e-4, 1e-4],
    )
    for rows, cols in ((slice(0, 3), slice(0, 3)), (slice(3, 6), slice(3, 6))):
        assert np.max(np.abs(H[rows, cols] - fd[rows, cols])) < 1e-6 * np.max(np.abs(H[rows, cols]))
    # the coupling block: zero at an equilibrium (relative to sqrt(K_rr K_phiphi)), else FD
    mixed_scale = math.sqrt(np.max(np.abs(H[:3, :3])) * np.max(np.abs(H[3:, 3:])))
    if where == "tilted":
        assert np.max(np.abs(H[:3, 3:])) > 1e-2 * mixed_scale
        assert np.max(np.abs(H[:3, 3:] - fd[:3, 3:])) < 1e-6 * np.max(np.abs(H[:3, 3:]))
    else:
        assert np.max(np.abs(H[:3, 3:])) < 1e-14 * mixed_scale  # the rounding of R0
        assert np.max(np.abs(fd[:3, 3:])) < 1e-6 * mixed_scale


@settings(max_examples=25, deadline=None)
@given(
    principal=st.lists(st.floats(1.0, 5.0), min_size=3, max_size=3),
    rotvec=st.lists(st.floats(-2.0, 2.0), min_size=3, max_size=3),
    tilt=st.lists(st.floats(-1.0, 1.0), min_size=3, max_size=3),
    pos=st.lists(st.floats(-0.8, 0.8), min_size=3, max_size=3),
    ellipticity=st.floats(0.0, 0.7),
)
def test_hessian_property(principal, rotvec, tilt, pos, ellipticity):
    """Any body, orientation, position and ellipticity: Hess U = central differences of U
    (1e-5 of the largest entry of the Hessian in units of w0, z_R and rad; h = 1e-4)."""
    trap = Trap(ellipticity=ellipticity, electric_field=1e7)
    Q = Rotation.from_rotvec(rotvec).as_matrix()
    body = fc.FocusBody(1e-17, (1e-31, 0.8e-31, 0.5e-31), Q @ np.diag(principal) @ Q.T * 1e-32)
    R = Rotation.from_rotvec(tilt).as_matrix()
    r = np.array(pos) * np.array([trap.waist, trap.waist, det.rayleigh_range(trap)])
    H = fc.potential_hessian(r, R, body, trap)
    steps = [1e-4 * trap.waist] * 2 + [1e-4 * det.rayleigh_range(trap)] + [1e-4] * 3
    fd = _fd_hessian(_u6(body, trap, R), np.concatenate([r, np.zeros(3)]), steps)
    S = np.diag(steps) * 1e4  # dimensionless coordinates (w0, w0, z_R, rad)
    Hs, fds = S @ H @ S, S @ fd @ S
    assert np.max(np.abs(Hs - fds)) < 1e-5 * np.max(np.abs(Hs))


@pytest.mark.parametrize("tilt", [None, [0.3, -0.2, 0.5]])
def test_libration_block_is_the_rotation_only_theory_at_the_focus(tilt):
    """r = 0, no scattering: the three librations and their vectors are those of
    models.rigid.libration_modes (frequencies 1e-12; vectors up to sign, 1e-9), for the example
    body and a tilted one (alpha axes off the inertia axes: coupled librations); the COM block
    is decoupled (coupling exactly 0)."""
    body = EXAMPLE if tilt is None else _tilted(EXAMPLE, tilt)
    trap = EXAMPLE_TRAP
    modes = fc.small_oscillations(body, trap, position=np.zeros(3), scattering=False)
    w, V = rg.libration_modes(body.rotor(trap))
    np.testing.assert_allclose(modes.libration_frequencies, w, rtol=1e-12)
    Vf = modes.vectors[3:, 3:]
    for j in range(3):
        s = np.sign(Vf[:, j] @ V[:, j])
        np.testing.assert_allclose(s * Vf[:, j], V[:, j], rtol=0, atol=1e-9 * np.max(np.abs(V)))
    assert np.all(modes.coupling == 0.0) and modes.coupling_ratio == 0.0
    assert np.all(modes.vectors[:3, 3:] == 0.0) or np.max(np.abs(modes.vectors[:3, 3:])) < 1e-12


def test_modes_solve_the_generalised_eigenproblem():
    """K v = w^2 M v (1e-10 of |M v| w_max^2) and V^T M V = 1 (1e-12), at the offset
    equilibrium with scattering (the stiffness symmetric on the axis)."""
    for b, trap in ((EXAMPLE, EXAMPLE_TRAP), (DUMBBELL, PAPER_TRAP)):
        m = fc.small_oscillations(b, trap)
        assert np.max(np.abs(m.stiffness - m.stiffness.T)) <= 1e-12 * np.max(np.abs(m.stiffness))
        resid = m.stiffness @ m.vectors - m.mass_matrix @ m.vectors * m.frequencies**2
        for j in range(6):  # relative to the column's own scale (a free mode: |K v| ~ 0)
            col = np.max(np.abs(m.mass_matrix @ m.vectors[:, j])) * np.max(m.frequencies) ** 2
            assert np.max(np.abs(resid[:, j])) <= 1e-10 * col
        np.testing.assert_allclose(m.vectors.T @ m.mass_matrix @ m.vectors, np.eye(6), atol=1e-12)


def test_coupling_vanishes_at_the_offset_equilibrium_and_not_for_a_tilted_body():
    """F9: at (r_eq, R0) with scattering the coupling block is zero (also by central
    differences of the total force and of the torque, 1e-7 of sqrt(K_rr K_phiphi)); for a tilted
    body off the focus it is -grad g tau_rot^T (1e-13) and the central differences agree (1e-6)."""
    body, trap = _tilted(EXAMPLE, [0.3, -0.2, 0.5]), EXAMPLE_TRAP
    m = fc.small_oscillations(body, trap)
    assert m.position[2] > 0 and m.coupling_ratio < 1e-14  # the rounding of R0
    R0 = m.rotation
    w0, zr = trap.waist, det.rayleigh_range(trap)
    scale = math.sqrt(np.max(np.abs(m.stiffness[:3, :3])) * np.max(np.abs(m.stiffness[3:, 3:])))

    def gen_force(r, R):
        return np.concatenate([fc.total_force(r, R, body, trap), fc.torque(r, R, body, trap)])

    def fd_stiffness(r, R):
        K = np.zeros((6, 6))
        for j in range(6):
            h = (1e-5 * w0 if j < 2 else 1e-5 * zr) if j < 3 else 1e-5
            dq = np.zeros(6)
            dq[j] = h
            plus = gen_force(r + dq[:3], fc.small_rotation_matrix(dq[3:]) @ R)
            minus = gen_force(r - dq[:3], fc.small_rotation_matrix(-dq[3:]) @ R)
            K[:, j] = -(plus - minus) / (2 * h)
        return K

    fd = fd_stiffness(m.position, R0)
    assert np.max(np.abs(fd[:3, 3:])) < 1e-7 * scale and np.max(np.abs(fd[3:, :3])) < 1e-7 * scale
    r = np.array([0.3 * w0, -0.2 * w0, 0.4 * zr])
    R = fc.small_rotation_matrix([0.2, -0.3, 0.1]) @ R0
    H = fc.potential_hessian(r, R, body, trap)
    want = -np.outer(fc.intensity_profile_gradient(r, trap), rg.lab_torque(body.rotor(trap), R))
    np.testing.assert_allclose(H[:3, 3:], want, rtol=1e-13, atol=1e-13 * np.max(np.abs(want)))
    K = fc.stiffness_matrix(r, R, body, trap)
    fd = fd_stiffness(r, R)
    assert np.max(np.abs(K[:3, 3:] - fd[:3, 3:])) < 1e-6 * np.max(np.abs(K[:3, 3:]))
    # the torque rows: d tau/dr = -(d2U/dphi dr), the transpose of the conservative coupling
    assert np.max(np.abs(K[3:, :3] - fd[3:, :3])) < 1e-6 * np.max(np.abs(K[3:, :3]))


# ----------------------------------------------------------------------------- API for info
def test_paper_dumbbell_numbers_and_the_info_entries():
    """The default config's dumbbell (built-in defaults, omega given: the COM uses the laser's
    E0): com_frequencies and equilibrium_offset are floats (rad/s, m); z_d/z_R = 0.146 within
    the paper's 0.14-0.16; the same numbers from the System, the particle and a trap without
    angular_frequency (1e-14); Omega_x = Omega_y (linear x, paraxial)."""
    cfg = load_config(None)
    s = cfg.system()
    assert s.trap.angular_frequency is not None
    w = fc.com_frequencies(s)
    off = fc.equilibrium_offset(s)
    assert all(isinstance(v, float) for v in (*w, *off))
    zr = det.rayleigh_range(s.trap)
    assert 0.14 <= off[2] / zr <= 0.16 and off[:2] == (0.0, 0.0)
    assert w[0] == w[1] and w[2] < w[0]
    plain = Trap(s.trap.wavelength, s.trap.power, s.trap.numerical_aperture)
    np.testing.assert_allclose(fc.com_frequencies(s.particle, plain), w, rtol=1e-14)
    np.testing.assert_allclose(fc.com_frequencies(System(s.particle, plain)), w, rtol=1e-14)
    # the COM frequencies at z_d lie within 5 % of the focal closed forms (the offset and the
    # scattering stiffness change them at the u_d^2 ~ 2 % level)
    np.testing.assert_allclose(w, fc.closed_form_com_frequencies(s), rtol=0.05)


def test_general_bodies_from_the_config_shapes():
    """A cluster RigidParticle and a bodies.RigidBody convert (extent from the geometry; a
    two-sphere cluster is the dumbbell: COM frequencies within 1e-6)."""
    from nanorotor.rigid_system import RigidParticle

    R = 85e-9
    cl = RigidParticle.cluster([((0, 0, -R), R), ((0, 0, R), R)], 2000.0, 1.458)
    body, _ = fc.as_focus_body(cl)
    assert body.extent == pytest.approx(4 * R, rel=1e-12)
    np.testing.assert_allclose(
        fc.com_frequencies(cl, PAPER_TRAP), fc.com_frequencies(DUMBBELL, PAPER_TRAP), rtol=1e-6
    )
    from nanorotor.bodies import cluster

    rb = cluster([((0, 0, -R), R), ((0, 0, R), R)], 2000.0, 1.458)
    b2, _ = fc.as_focus_body(rb)  # a bodies.RigidBody: no geometry kept, extent unknown
    assert b2.extent is None and b2.mass == body.mass
    np.testing.assert_allclose(b2.alpha, body.alpha, rtol=1e-14)
