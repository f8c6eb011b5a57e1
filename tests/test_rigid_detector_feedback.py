"""Issue 22: the in-loop 45-degree PBS and split-detector signals of a general rigid body
(nanorotor.feedback.rigid_detector): the coefficient array, the calibrated signal q and the
rate vector h with q q' = h . Omega_body, for the kernel.

Second routes: the trace route of nanorotor.detection (lab tensor -> dipole -> aperture
kernels, tests/test_rigid_detection.py) for q and its calibration; 4th-order central
differences of q^2/2 (q by the trace route) along exact rotations for h; the symmetric engine's
calibrated DetectorSignal (q and product) for a symmetric top on the general engine. Tolerances:
1e-12 of the scale where the routes are algebraically equal (rounding: measured ~1e-14); 1e-9 for
the finite differences at 1e-3 rad (truncation ~d^4 = 1e-12, rounding ~1e-13; measured <= 8e-12).
"""

from __future__ import annotations

import numpy as np
import pytest
from numba import njit

from nanorotor.config import parse_config
from nanorotor.feedback.rigid_detector import (
    FORM_SIZE,
    detector_rate_vector,
    rigid_detector_form,
    rigid_detector_signal,
)
from nanorotor.feedback.signals import DetectorSignal
from nanorotor.integrators.rigid_kernel import _rows
from nanorotor.models.rigid import rotation_matrix
from nanorotor.rigid_system import RigidSystem
from nanorotor.trap import Trap

from .test_rigid_detection import (
    ASYMMETRIC,
    _body,
    _random_rotations,
    _rodrigues,
    _trace_power,
)

DETECTORS = [("pbs45", "p45", "py"), ("split", "px", "pz")]  # (detector, trace, ideal signal)


@pytest.mark.parametrize("detector, key, _", DETECTORS)
@pytest.mark.parametrize("ellipticity", [0.0, 0.3])
def test_in_loop_signal_is_the_calibrated_trace(detector, key, _, ellipticity):
    """q of the coefficient array equals (P - P(R0))/slope of the trace route at any
    orientation. The calibration, by the trace route: q(R0) = 0 and dq/dtheta = 1 for the
    rotation that moves the long axis from x toward y (pbs45: about lab z) or z (split: about
    -y); with linear polarisation the rotations about the other two lab axes give 0, so q ->
    n_x n_y or n_x n_z to first order in every direction (elliptical polarisation: the split
    signal also sees the rotation about x at first order, measured -1.48)."""
    trap = Trap(ellipticity=ellipticity)
    coef = rigid_detector_form(detector, particle=ASYMMETRIC, trap=trap)
    assert coef.shape == (FORM_SIZE,)
    R = _random_rotations(100, 7)
    q, _h = rigid_detector_signal(R, coef)
    P = _trace_power(R, ASYMMETRIC, trap, key)
    np.testing.assert_allclose(q, (P - coef[29]) * coef[30], rtol=0, atol=1e-12 * np.abs(q).max())
    R0 = ASYMMETRIC.rotor(trap).polarizability_axes.T  # e1 -> x, e2 -> y
    q0 = (_trace_power(R0, ASYMMETRIC, trap, key) - coef[29]) * coef[30]
    assert abs(q0) < 1e-12 * np.abs(q).max()
    d = 1e-3
    grad = []
    for axis in np.eye(3):  # dq/dtheta about lab x, y, z at R0
        Rs = np.stack([_rodrigues(t * axis) @ R0 for t in (-2 * d, -d, d, 2 * d)])
        s = (_trace_power(Rs, ASYMMETRIC, trap, key) - coef[29]) * coef[30]
        grad.append((s[0] - 8 * s[1] + 8 * s[2] - s[3]) / (12 * d))
    want = [0.0, 0.0, 1.0] if detector == "pbs45" else [0.0, -1.0, 0.0]
    if ellipticity == 0.0:
        np.testing.assert_allclose(grad, want, rtol=0, atol=1e-9)
    else:
        comp = 2 if detector == "pbs45" else 1
        assert grad[comp] == pytest.approx(want[comp], abs=1e-9)


@pytest.mark.parametrize("detector, key, _", DETECTORS)
@pytest.mark.parametrize("ellipticity", [0.0, 0.3])
def test_rate_vector_is_the_derivative_along_rotations(detector, key, _, ellipticity):
    """h . Omega = d(q^2/2)/dt along R(t) = R exp(t [Omega]_x), q from the trace route (4th
    order central differences at 1e-3 rad)."""
    trap = Trap(ellipticity=ellipticity)
    coef = rigid_detector_form(detector, particle=ASYMMETRIC, trap=trap)
    rng = np.random.default_rng(8)
    R = _random_rotations(12, 9)
    _, h = rigid_detector_signal(R, coef)
    d = 1e-3
    for i in range(R.shape[0]):
        omega = rng.normal(size=3)
        omega /= np.linalg.norm(omega)
        Rs = np.stack([R[i] @ _rodrigues(t * omega) for t in (-2 * d, -d, d, 2 * d)])
        s = 0.5 * ((_trace_power(Rs, ASYMMETRIC, trap, key) - coef[29]) * coef[30]) ** 2
        fd = (s[0] - 8 * s[1] + 8 * s[2] - s[3]) / (12 * d)
        assert h[i] @ omega == pytest.approx(fd, abs=1e-9 * np.abs(h).max())


@pytest.mark.parametrize(
    "extra", [{}, {"trap": {"angular_frequency": 2.19e6}}], ids=["laser", "omega"]
)
@pytest.mark.parametrize("detector, key, signal", DETECTORS)
def test_a_symmetric_top_gets_the_symmetric_engines_modulation(extra, detector, key, signal):
    """The dumbbell's general system: q and h . Omega equal the symmetric engine's calibrated
    detector signal (config.system()'s detector_form) and its product q q' for n' = omega x n,
    to 1e-12 (the calibrated q does not depend on E0, which the general engine sets from omega
    when trap.angular_frequency is given)."""
    fb = {"signal": signal, "strength": "1e8 s/m^2"}
    sym = parse_config({**extra, "feedback": {**fb, "detector": detector}}).system()
    gen = parse_config({**extra, "feedback": fb, "run": {"engine": "general"}}).system()
    assert isinstance(gen, RigidSystem)
    coef = rigid_detector_form(detector, particle=gen.particle, trap=gen.trap)
    sig = DetectorSignal(detector, sym.feedback.detector_form)
    R = _random_rotations(200, 10)
    q, h = rigid_detector_signal(R, coef)
    n = R @ gen.rotor.long_axis
    np.testing.assert_allclose(q, sig.q(n), rtol=0, atol=1e-12 * np.abs(q).max())
    Omega = np.random.default_rng(11).normal(size=(200, 3)) * 3e5  # rad/s, body frame
    ndot = np.cross(np.einsum("nij,nj->ni", R, Omega), n)
    want = sig.product(n, ndot)
    np.testing.assert_allclose(
        np.sum(h * Omega, axis=-1), want, rtol=0, atol=1e-12 * np.abs(want).max()
    )


@njit(cache=True)
def _kernel_c0(q, coef, inv_i):
    """How the kernel calls it: the rows of R(q) (rigid_kernel._rows), c0 = I^-1 h."""
    u0, u1, u2, v0, v1, v2, r0, r1, r2 = _rows(q[0], q[1], q[2], q[3])
    h0, h1, h2 = detector_rate_vector(u0, u1, u2, v0, v1, v2, r0, r1, r2, coef)
    return inv_i[0] * h0, inv_i[1] * h1, inv_i[2] * h2


def test_the_kernel_call_with_rows_gives_c0():
    """detector_rate_vector inlined into a compiled caller with the kernel's _rows: c0 . pi =
    h . I^-1 pi, as rigid_detector_signal (unit quaternions)."""
    trap = Trap()
    coef = rigid_detector_form("pbs45", particle=ASYMMETRIC, trap=trap)
    inv_i = 1.0 / np.array(ASYMMETRIC.moments_of_inertia)
    q = np.random.default_rng(12).normal(size=(20, 4))
    q /= np.linalg.norm(q, axis=-1, keepdims=True)
    _, h = rigid_detector_signal(rotation_matrix(q), coef)
    c0 = np.array([_kernel_c0(x, coef, inv_i) for x in q])
    np.testing.assert_allclose(c0, h * inv_i, rtol=0, atol=1e-14 * np.abs(h * inv_i).max())


def test_bad_detector_forms_are_refused():
    trap = Trap()
    with pytest.raises(ValueError, match="detector must be one of"):
        rigid_detector_form("pbs", particle=ASYMMETRIC, trap=trap)
    oblate = _body(np.diag([4.3e-32, 4.3e-32, 3.0e-32]))  # a1 = a2: p_y has no linear response
    with pytest.raises(ValueError, match="no small-angle response"):
        rigid_detector_form("pbs45", particle=oblate, trap=trap)
    assert rigid_detector_form("split", particle=oblate, trap=trap)[30] != 0.0
    with pytest.raises(ValueError, match="31 numbers"):
        rigid_detector_signal(np.eye(3), np.zeros(FORM_SIZE))
