"""Issue 22: the detector traces p45/px of a general rigid body from its full polarizability
tensor (nanorotor.detection's tensor route, nanorotor.outputs.detector) and their place in the
general engine's outputs (the in-loop signal: tests/test_rigid_detector_feedback.py).

Second routes: the symmetric top's own detector (angles -> induced_dipole) for a symmetric top,
directly and on the general engine; for an asymmetric body, the dipole from the principal axes
(sum_k alpha_k (n_k . E) n_k, no lab tensor) and the pi rotation about the beam axis (P45 even,
Px odd). Tolerances: 1e-12 of the signal scale (the routes are algebraically equal; rounding,
measured ~1e-14).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

import nanorotor
from nanorotor import detection as det
from nanorotor.config import ConfigError, parse_config
from nanorotor.ensemble import initial_states, integrate_states
from nanorotor.models.rigid import EXAMPLE_BODY, rotation_matrix
from nanorotor.outputs import OutputPlan
from nanorotor.outputs.detector import detector_model, detector_traces
from nanorotor.rigid_system import RigidParticle, RigidSystem
from nanorotor.trap import Trap


def _rodrigues(w: np.ndarray) -> np.ndarray:
    """exp([w]_x) (3, 3) for a rotation vector w (rad)."""
    th = float(np.linalg.norm(w))
    K = np.array([[0.0, -w[2], w[1]], [w[2], 0.0, -w[0]], [-w[1], w[0], 0.0]])
    if th == 0.0:
        return np.eye(3)
    return np.eye(3) + math.sin(th) / th * K + (1.0 - math.cos(th)) / th**2 * K @ K


def _tilted_tensor() -> np.ndarray:
    """The issue-13 example body's alpha (3.0, 3.3, 4.3)e-32 C m^2/V with its axes tilted off
    the body axes: a full symmetric table."""
    Q = _rodrigues(np.array([0.3, -0.5, 0.8]))
    return Q @ np.diag(EXAMPLE_BODY["polarizability"]) @ Q.T


def _body(alpha: np.ndarray) -> RigidParticle:
    return RigidParticle.from_tensors(2.06e-17, EXAMPLE_BODY["moments_of_inertia"], alpha, 85e-9)


ASYMMETRIC = _body(_tilted_tensor())


def _random_rotations(n: int, seed: int) -> np.ndarray:
    return rotation_matrix(np.random.default_rng(seed).normal(size=(n, 4)))


def _trace_power(R: np.ndarray, particle: RigidParticle, trap: Trap, key: str) -> np.ndarray:
    """The detector power less its incident constant (W) by the trace route (lab tensor ->
    dipole -> aperture kernels), at the force-balance offset."""
    alpha = particle.polarizability_tensor
    A = det.effective_polarizability_tensor(alpha, trap.wavelength)
    z = det.axial_offset_force_balance_tensor(alpha, trap)
    s = det.detector_signals_from_polarizability(
        R @ A @ np.swapaxes(R, -1, -2), trap=trap, offset=z
    )
    return s[key] - s[f"{key}_incident"]


# --- the tensor route of nanorotor.detection ---------------------------------------------------


def test_tensor_route_of_a_symmetric_top_is_its_own_route():
    """R diag(a_x, a_x, a_z)_eff R^T through detector_signals_from_polarizability equals
    detector_signals(alpha, beta) (z-y'-z'' angles, any gamma), and the tensor force balance
    is the symmetric top's offset."""
    sym = parse_config({}).system()
    p, trap = sym.particle, sym.trap
    a_x, a_z = (complex(a).real for a in p.polarizability)
    A = det.effective_polarizability_tensor(np.diag([a_x, a_x, a_z]), trap.wavelength)
    e_x, e_z = det.effective_polarizability(p, trap.wavelength)
    np.testing.assert_allclose(np.diag(A), [e_x, e_x, e_z], rtol=1e-15)
    z = det.axial_offset_force_balance_tensor(np.diag([a_x, a_x, a_z]), trap)
    assert z == pytest.approx(det.axial_offset_force_balance(p, trap), rel=1e-14)
    rng = np.random.default_rng(4)
    a, b, g = rng.uniform(0, 2 * np.pi, 50), rng.uniform(0, np.pi, 50), rng.uniform(0, 6, 50)
    Rz = lambda t: _stack_rot(t, 2)  # noqa: E731
    R = Rz(a) @ _stack_rot(b, 1) @ Rz(g)  # body -> lab, body z = n(alpha, beta)
    tensor = det.detector_signals_from_polarizability(
        R @ A @ np.swapaxes(R, -1, -2), trap=trap, offset=z
    )
    direct = det.detector_signals(a, b, particle=p, trap=trap, offset=z)
    for k in ("p45", "px", "sum"):
        scale = np.max(np.abs(direct[k]))
        np.testing.assert_allclose(tensor[k], direct[k], rtol=0, atol=1e-12 * scale)


def _stack_rot(t: np.ndarray, axis: int) -> np.ndarray:
    c, s = np.cos(t), np.sin(t)
    R = np.zeros(t.shape + (3, 3))
    i, j = (axis + 1) % 3, (axis + 2) % 3  # cyclic: a right-handed rotation by t
    R[..., axis, axis] = 1.0
    R[..., i, i] = c
    R[..., j, j] = c
    R[..., i, j] = -s
    R[..., j, i] = s
    return R


@pytest.mark.parametrize("ellipticity", [0.0, 0.3])
def test_asymmetric_traces_equal_the_dipole_of_the_principal_axes(ellipticity):
    """A tilted, asymmetric tensor: the traces from quaternions equal the powers of the dipole
    p = sum_k alpha_eff(a_k) (n_k . E_inc) n_k, n_k = R e_k the lab principal axes (no tensor
    product), through the same aperture kernels."""
    trap = Trap(ellipticity=ellipticity)
    system = RigidSystem(ASYMMETRIC, trap)
    model = detector_model(system)
    assert model.method == "tensor"
    q = np.random.default_rng(5).normal(size=(3, 40, 4))
    q /= np.linalg.norm(q, axis=-1, keepdims=True)
    traces = detector_traces(q, model)
    w, V = np.linalg.eigh(ASYMMETRIC.polarizability_tensor)
    eff = np.array([det.radiation_reaction_polarizability(x, trap.wavelength) for x in w])
    n_k = rotation_matrix(q) @ V  # columns: the lab principal axes
    E = complex(det.incident_field_on_axis(model.offset, trap)) * det.polarization_vector(
        ellipticity
    )
    proj = np.einsum("...ik,i->...k", n_k, E)  # n_k . E
    p = np.einsum("k,...k,...ik->...i", eff, proj, n_k)
    want = det.signals_from_dipole(p, model.kernels)
    for k in ("p45", "px"):
        scale = np.max(np.abs(want[k]))
        assert scale > 0
        np.testing.assert_allclose(traces[k], want[k], rtol=0, atol=1e-12 * scale)


def test_a_half_turn_about_the_beam_keeps_p45_and_flips_px():
    """Rotating any body by pi about the beam axis z maps the dipole to (p_x, p_y, -p_z) (linear
    x polarisation); by the mirror symmetries of the aperture P45 is even and Px odd in p_z."""
    system = RigidSystem(ASYMMETRIC, Trap())
    model = detector_model(system)
    q = np.random.default_rng(6).normal(size=(2, 30, 4))
    q /= np.linalg.norm(q, axis=-1, keepdims=True)
    # q_z(pi) (x) q = (0, 0, 0, 1) (x) (w, x, y, z) = (-z, -y, x, w)
    turned = np.stack([-q[..., 3], -q[..., 2], q[..., 1], q[..., 0]], axis=-1)
    np.testing.assert_allclose(
        rotation_matrix(turned), np.diag([-1.0, -1.0, 1.0]) @ rotation_matrix(q), atol=1e-15
    )
    a, b = detector_traces(q, model), detector_traces(turned, model)
    for k, sign in (("p45", 1.0), ("px", -1.0)):
        scale = np.max(np.abs(a[k]))
        np.testing.assert_allclose(b[k], sign * a[k], rtol=0, atol=1e-12 * scale)
    assert np.max(np.abs(a["px"])) > 0.1 * np.max(np.abs(a["p45"]))  # px not trivially 0


# --- the traces of the general engine -----------------------------------------------------------

RUN = {
    "initial": {"quaternion": [0.9, 0.1, 0.35, 0.2], "body_angular_velocity": [2e5, -1e5, 3e5]},
    "run": {"trajectories": 2, "duration": "60 us", "seed": 1},
    "output": {"sample_interval": "2 us"},
}


def test_general_engine_traces_of_the_dumbbell_are_the_symmetric_routes():
    """The dumbbell on the general engine writes p45, px from its quaternions; the symmetric
    top's detector (the long axis n = R e_z -> angles -> induced_dipole) on the same samples
    gives the same traces to 1e-12 of the signal scale (measured ~1e-14)."""
    ds = nanorotor.simulate(
        RUN,
        {"run.engine": "general", "output.variables": ["quaternion", "p45", "px"]},
        progress=False,
    )
    sym = parse_config({**RUN, "output": {**RUN["output"], "variables": ["p_y"]}}).system()
    n = rotation_matrix(ds["quaternion"].values)[..., :, 2]
    want = detector_traces(n, detector_model(sym, method="dipole"))
    for k in ("p45", "px"):
        scale = np.max(np.abs(want[k]))
        assert scale > 0
        np.testing.assert_allclose(ds[k].values, want[k], rtol=0, atol=1e-12 * scale)
        assert ds[k].attrs["units"] == "W"


def test_an_asymmetric_body_reduces_its_traces():
    """A rigid body with a full polarizability table: p45 written and reduced (statistics) on
    the general engine, equal to detector_traces of its written quaternions."""
    body = {
        "shape": "rigid",
        "mass": "2.06e-17 kg",
        "moments_of_inertia": list(EXAMPLE_BODY["moments_of_inertia"]),
        "polarizability": _tilted_tensor().tolist(),
        "feedback_length": "85 nm",
    }
    out = {**RUN["output"], "variables": ["quaternion", "p45", "px"], "statistics": ["p45"]}
    data = {**RUN, "particle": body, "output": out}
    cfg = parse_config(data)
    assert cfg.engine == "general"
    ds = nanorotor.simulate(data, progress=False)
    model = detector_model(cfg.system())
    want = detector_traces(ds["quaternion"].values, model)
    np.testing.assert_array_equal(ds["p45"].values, want["p45"])
    np.testing.assert_array_equal(ds["px"].values, want["px"])
    np.testing.assert_allclose(
        ds["p45_mean"].values,
        want["p45"].mean(axis=0),
        rtol=0,
        atol=1e-12 * np.abs(want["p45"]).max(),
    )
    # OutputPlan.series of the chunk's (q, pi): the rigid observables and the same traces
    system, times, idx = cfg.system(), cfg.sample_times(), np.arange(2)
    q, pi = integrate_states(cfg, system, initial_states(cfg, system, idx), times, indices=idx)
    plan = OutputPlan(2, cfg.output.sample_interval, cfg.n_samples, statistics=("p45", "p_y"))
    series = plan.series(q, pi, system, times, indices=idx)
    np.testing.assert_array_equal(series["p45"], want["p45"])
    n = rotation_matrix(q) @ system.rotor.long_axis
    np.testing.assert_array_equal(series["p_y"], n[..., 0] * n[..., 1])


def test_the_traces_run_on_both_engines_but_not_with_omega_on_the_general():
    """p45/px need no engine: a dumbbell asking for quaternions and p45 runs on the general
    engine, an ellipsoid with p45 too; with trap.angular_frequency the general engine's E0 is
    not the laser's, so the general engine refuses the traces (W ~ E0^2) with the reason."""
    traces = {"variables": ["quaternion", "p45"]}
    assert parse_config({"output": traces}).engine == "general"
    ellipsoid = {"shape": "ellipsoid", "semi_axes": ["150 nm", "90 nm", "60 nm"]}
    assert (
        parse_config({"particle": ellipsoid, "output": {"variables": ["px"]}}).engine == "general"
    )
    omega = {"trap": {"angular_frequency": 2.19e6}, "output": {"variables": ["p45"]}}
    assert parse_config(omega).engine == "symmetric"
    with pytest.raises(ConfigError) as err:
        parse_config({**omega, "run": {"engine": "general"}})
    assert "trap.angular_frequency with output p45 / px" in str(err.value)
    # why: the general system's field gives omega; its traces are (E0_gen/E0_laser)^2 = 1.198
    # times the symmetric engine's (docs/detection.md: 20 %)
    sym = parse_config(omega).system()
    gen = parse_config({"trap": omega["trap"], "run": {"engine": "general"}}).system()
    q = np.random.default_rng(13).normal(size=(1, 20, 4))
    q /= np.linalg.norm(q, axis=-1, keepdims=True)
    a = detector_traces(rotation_matrix(q)[..., :, 2], detector_model(sym))["p45"]
    b = detector_traces(q, detector_model(gen))["p45"]
    ratio = (gen.trap.field_amplitude / sym.trap.field_amplitude) ** 2
    assert ratio == pytest.approx(1.198, abs=1e-3)
    np.testing.assert_allclose(b, ratio * a, rtol=0, atol=1e-12 * np.abs(b).max())


def test_the_offset_of_a_tensor_is_eq19_of_its_long_axis():
    """The force balance of a general body is Eq. 19 with alpha_bar from its largest principal
    value a1 (alpha_bar R^3 = a1 / (4 pi eps0): R drops out); the example body's z_d = 413 nm
    (docs/detection.md)."""
    trap = Trap()
    alpha = ASYMMETRIC.polarizability_tensor
    a1 = max(np.linalg.eigvalsh(alpha))
    R = 85e-9
    bar = a1 / (4 * math.pi * det.EPS0 * R**3)
    eq19 = det.axial_offset_formula(bar, R, trap.wavelength, trap.numerical_aperture)
    z = det.axial_offset_force_balance_tensor(alpha, trap)
    assert z / det.rayleigh_range(trap) == pytest.approx(eq19, rel=1e-12)
    assert z == pytest.approx(413e-9, abs=0.5e-9)


def test_what_the_tensor_route_refuses():
    with pytest.raises(ValueError, match="real symmetric"):
        det.effective_polarizability_tensor(np.array([[1.0, 2.0, 0], [0, 1, 0], [0, 0, 1]]), 1e-6)
    system = RigidSystem(ASYMMETRIC, Trap())
    with pytest.raises(ValueError, match="method 'tensor'"):
        detector_model(system, method="dipole")
    with pytest.raises(ValueError, match="general body's"):
        detector_model(parse_config({}).system(), method="tensor")
    with pytest.raises(ValueError, match=r"\(trajectories, samples, 4\)"):
        detector_traces(np.ones((1, 2, 3)), detector_model(system))
