"""The centre of mass in the Gaussian focus, integrated with the rotation (issue 25; the general
kernel's ``com`` gate, nanorotor.integrators.com_step).

Second routes: the kernel's force against nanorotor.focus (the field's own gradient and
scattering force, written independently in numpy); the simulated oscillation frequencies
against the 6x6 small-oscillation theory (focus.small_oscillations); the equilibrium of the
theory's Newton solve is a rest point of the kernel; the Hamiltonian of the six degrees of
freedom conserved without the (non-conservative) scattering force; at the focus without
scattering the six-DOF kernel is the rotation-only kernel bitwise.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from nanorotor import constants as sc
from nanorotor import focus
from nanorotor.config import parse_config
from nanorotor.integrators.com_step import com_acceleration, com_parameters
from nanorotor.integrators.fast_rigid import integrate_rigid_fast
from nanorotor.models import rigid as rg
from nanorotor.models.rigid_modes import thermal_states
from nanorotor.noise.rigid_noise import RigidNoise

#: the asymmetric example body's tensors in a focus (mass of the paper's dumbbell)
ASYMMETRIC = focus.FocusBody(
    2.06e-17,
    (1.0e-31, 0.8e-31, 0.3e-31),
    ((3.0e-32, 1e-33, 0), (1e-33, 3.3e-32, 0), (0, 0, 4.3e-32)),
)


def _dumbbell():
    cfg = parse_config({})
    body, _ = focus.as_focus_body(cfg.system())
    return body, cfg.trap.build()


def _bodies():
    body, trap = _dumbbell()
    elliptic = dataclasses.replace(trap, ellipticity=0.39)
    return {"dumbbell": (body, trap), "asymmetric": (ASYMMETRIC, elliptic)}


def _quaternion(R):
    x, y, z, w = Rotation.from_matrix(R).as_quat()
    return np.array([w, x, y, z])


def _alpha6(rotor):
    a = rotor.polarizability_tensor
    return np.array([a[0, 0], a[0, 1], a[0, 2], a[1, 1], a[1, 2], a[2, 2]])


@pytest.mark.parametrize("name", ["dumbbell", "asymmetric"])
def test_kernel_force_is_the_focus_force(name):
    """The compiled acceleration (gradient + scattering + gravity) equals
    focus.total_force / m, and g the intensity profile, to rounding, at random positions
    around the focus and random orientations (linear and elliptical light)."""
    body, trap = _bodies()[name]
    rotor = body.rotor(trap)
    gravity = (0.3, -9.81, 2.0)
    cp = com_parameters(rotor, trap, body.mass, gravity=gravity)
    wx, wy = rotor.field_weights
    rng = np.random.default_rng(2)
    for _ in range(20):
        r = rng.normal(size=3) * np.array([4e-7, 4e-7, 1.2e-6])
        R = Rotation.from_rotvec(rng.normal(size=3)).as_matrix()
        want = focus.total_force(r, R, body, trap, gravity=gravity) / body.mass
        u, v = R[0], R[1]  # the kernel's rows: u = R^T x, v = R^T y
        g, *a = com_acceleration.py_func(*r, *u, *v, _alpha6(rotor), 2 * wx, 2 * wy, cp)
        np.testing.assert_allclose(a, want, rtol=1e-12, atol=1e-12 * np.abs(want).max())
        assert g == pytest.approx(float(focus.intensity_profile(r, trap)), rel=1e-14)


def _at_rest(body, trap, displacement, pi=(0.0, 0.0, 0.0), scattering=True):
    """One trajectory per row of ``displacement`` (m, from the equilibrium), at the orientational
    equilibrium with body angular momentum ``pi``."""
    r_eq, R0 = focus.equilibrium(body, trap, scattering=scattering)
    n = len(displacement)
    q0 = np.repeat(_quaternion(R0)[None], n, axis=0)
    pi0 = np.repeat(np.asarray(pi, dtype=float)[None], n, axis=0)
    c0 = np.zeros((n, 6))
    c0[:, :3] = r_eq + np.asarray(displacement)
    return r_eq, R0, q0, pi0, c0


def _crossing_frequency(x, t):
    """Angular frequency (rad/s) from the upward zero crossings of x - mean (linear interp.)."""
    x = x - x.mean()
    i = np.flatnonzero((x[:-1] < 0) & (x[1:] >= 0))
    tz = t[i] - x[i] * (t[i + 1] - t[i]) / (x[i + 1] - x[i])
    return 2 * math.pi * (tz.size - 1) / (tz[-1] - tz[0])


def test_simulated_frequencies_are_the_small_oscillation_theory():
    """The paper's dumbbell in its focus, released 1 nm from the equilibrium along x, y, z, and
    with a small libration about lab z: the zero-crossing frequencies over 0.2 ms equal the
    6x6 theory's (three COM frequencies, the libration at the offset z_d, where the intensity is
    1/(1 + u_d^2) of the focus's) to 2e-6 (the 1 nm amplitude's anharmonic shift is ~4e-7)."""
    body, trap = _dumbbell()
    rotor = body.rotor(trap)
    modes = focus.small_oscillations(body, trap)
    w_com = modes.com_frequencies
    disp = 1e-9 * np.eye(3)
    _, R0, q0, pi0, c0 = _at_rest(body, trap, np.vstack([disp, np.zeros(3)]))
    w_lib = max(modes.libration_frequencies)
    pi0[3] = body.inertia * (R0.T @ [0.0, 0.0, 1e-4 * w_lib])  # ~1e-4 rad about lab z
    times = np.arange(0, 2e-4 + 1e-12, 1e-7)
    out = np.empty((4, times.size, 6))
    q, pi = integrate_rigid_fast(
        rotor, None, q0, pi0, times, com=focus_com(rotor, trap, body), com0=c0, com_out=out
    )
    for k in range(3):
        assert _crossing_frequency(out[k, :, k], times) == pytest.approx(w_com[k], rel=2e-6)
    # the libration about lab z: the z component of the rotation vector of R R0^T
    R = rg.rotation_matrix(q[3])
    phi_z = Rotation.from_matrix(R @ R0.T).as_rotvec()[:, 2]
    assert _crossing_frequency(phi_z, times) == pytest.approx(w_lib, rel=2e-6)
    assert w_lib < max(rg.libration_modes(rotor)[0]) * (1 - 1e-3)  # the offset is seen


def focus_com(rotor, trap, body, scattering=True):
    return com_parameters(rotor, trap, body.mass, scattering=scattering)


def test_the_theory_equilibrium_is_a_rest_point_of_the_kernel():
    """Started at focus.equilibrium (scattering force on: z_d = 0.146 z_R for the paper's
    dumbbell) at rest, the body stays there: |r - r_eq| < 1e-6 z_d over 0.1 ms (the Newton
    solve of the theory against the kernel's own force)."""
    body, trap = _dumbbell()
    rotor = body.rotor(trap)
    r_eq, _, q0, pi0, c0 = _at_rest(body, trap, np.zeros((1, 3)))
    assert 0.14 < r_eq[2] / focus.rayleigh_range(trap) < 0.16
    times = np.arange(0, 1e-4 + 1e-12, 1e-6)
    out = np.empty((1, times.size, 6))
    integrate_rigid_fast(
        rotor, None, q0, pi0, times, com=focus_com(rotor, trap, body), com0=c0, com_out=out
    )
    assert np.max(np.abs(out[0, :, :3] - r_eq)) < 1e-6 * r_eq[2]


def _hamiltonian(body, trap, q, pi, c):
    """pi.I^-1 pi/2 + m v^2/2 + g(r) U_rot(R) (J) of samples (N, S, ...)."""
    R = rg.rotation_matrix(q)
    kin = 0.5 * np.sum(pi**2 / body.inertia, axis=-1)
    u = focus.rotational_potential(body, R, trap)
    g = focus.intensity_profile(c[..., :3], trap)
    return kin + 0.5 * body.mass * np.sum(c[..., 3:] ** 2, axis=-1) + g * u


@pytest.mark.parametrize("name", ["dumbbell", "asymmetric"])
def test_six_dof_energy_is_conserved_without_scattering(name):
    """Without the scattering force the six degrees of freedom are Hamiltonian: from thermal
    states at 300 K (4 trajectories), the energy above the minimum drifts by < 1e-6 of its
    initial value over 20 ms at the default step (the issue's bound; measured: see the
    assertion message)."""
    body, trap = _bodies()[name]
    rotor = body.rotor(trap)
    rng = np.random.default_rng(5)
    modes = focus.small_oscillations(body, trap, scattering=False)
    kT = sc.k * 300.0
    n = 4
    sig_r = np.sqrt(kT / (body.mass * np.square(modes.com_frequencies)))
    disp = rng.normal(size=(n, 3)) * sig_r
    _, R0, _, _, c0 = _at_rest(body, trap, disp, scattering=False)
    c0[:, 3:] = rng.normal(size=(n, 3)) * math.sqrt(kT / body.mass)
    q0, pi0 = thermal_states(rotor, np.arange(n), 5, 300.0)
    times = np.linspace(0.0, 20e-3, 201)
    out = np.empty((n, times.size, 6))
    q, pi = integrate_rigid_fast(
        rotor,
        None,
        q0,
        pi0,
        times,
        com=focus_com(rotor, trap, body, scattering=False),
        com0=c0,
        com_out=out,
    )
    H = _hamiltonian(body, trap, q, pi, out)
    h_min = float(
        _hamiltonian(
            body, trap, _quaternion(R0)[None, None], np.zeros((1, 1, 3)), np.zeros((1, 1, 6))
        )[0, 0]
    )
    drift = np.max(np.abs(H - H[:, :1]) / (H[:, :1] - h_min))
    assert drift < 1e-6, drift


@pytest.mark.parametrize("name", ["dumbbell", "asymmetric"])
def test_at_the_focus_without_scattering_the_rotation_is_the_rotation_kernel_bitwise(name):
    """At r = 0, v = 0 without scattering or gravity, g = 1 and the force vanishes exactly, so
    the six-DOF kernel's rotation is the rotation-only kernel's, bitwise (thermal states; a
    diagonal and a full body tensor)."""
    body, trap = _bodies()[name]
    rotor = body.rotor(trap)
    q0, pi0 = thermal_states(rotor, np.arange(40), 1, 300.0)
    times = np.linspace(0.0, 1e-4, 11)
    a = integrate_rigid_fast(rotor, None, q0, pi0, times)
    out = np.empty((40, times.size, 6))
    b = integrate_rigid_fast(
        rotor, None, q0, pi0, times, com=focus_com(rotor, trap, body, scattering=False),
        com0=np.zeros((40, 6)), com_out=out,
    )  # fmt: skip
    assert np.array_equal(a[0], b[0]) and np.array_equal(a[1], b[1])
    assert not np.any(out)


def test_six_dof_refuses_what_it_does_not_model():
    """Noise, and a centre of mass faster than every libration (the step rule's), are refused."""
    body, trap = _dumbbell()
    rotor = body.rotor(trap)
    _, _, q0, pi0, c0 = _at_rest(body, trap, np.zeros((1, 3)))
    times = np.linspace(0, 1e-5, 3)
    out = np.empty((1, 3, 6))
    cp = focus_com(rotor, trap, body)
    noise = RigidNoise(wavelength=trap.wavelength)
    with pytest.raises(ValueError, match="without noise"):
        integrate_rigid_fast(
            rotor, None, q0, pi0, times, com=cp, com0=c0, com_out=out, noise=noise,
            rng_state=np.zeros((1, 4), dtype=np.uint64),
        )  # fmt: skip
    light = com_parameters(rotor, trap, body.mass * 1e-3)
    with pytest.raises(ValueError, match="faster than the fastest libration"):
        integrate_rigid_fast(rotor, None, q0, pi0, times, com=light, com0=c0, com_out=out)
