"""The fast engine of a general rigid body (issue 13): the compiled kernel against the DOP853
reference route, long-run energy drift, the noise physics (gas equipartition per axis, shot-noise
heating rate, reduction to the symmetric top's numbers), the symmetric-top equivalence and
reproducibility for any chunking or thread count."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import constants as sc

from nanorotor import noise as sym_noise
from nanorotor.integrators.compositions import COMPOSITIONS, DEFAULT_COMPOSITION
from nanorotor.integrators.fast import integrate_vector
from nanorotor.integrators.fast_rigid import (
    BALANCED,
    EXACT,
    KINETIC_SPLITTINGS,
    drift_plan,
    drift_sequence,
    integrate_rigid_fast,
    rigid_rate_bound,
)
from nanorotor.integrators.reference_rigid import integrate_rigid
from nanorotor.integrators.rigid_flows import kick_exact
from nanorotor.models import rigid as rg
from nanorotor.noise.rigid_noise import (
    RigidNoise,
    rigid_shot_noise_diffusion,
    rigid_shot_noise_heating_rate,
    symmetric_top_damping,
)
from nanorotor.particle import Dumbbell
from nanorotor.state import energy_vector
from nanorotor.streams import noise_rng_states
from nanorotor.system import System
from nanorotor.trap import Trap

# the standard asymmetric example of issue 13 (long axis = body z, middle = body y)
EXAMPLE = rg.EXAMPLE_BODY


def _tilted_alpha() -> np.ndarray:
    """The example's alpha with its axes tilted away from the principal axes of inertia."""
    from scipy.spatial.transform import Rotation

    Rt = Rotation.from_rotvec([0.25, -0.4, 0.3]).as_matrix()
    return Rt @ np.diag(EXAMPLE["polarizability"]) @ Rt.T


@pytest.fixture(scope="module")
def example():
    return rg.RigidRotor(**EXAMPLE)


@pytest.fixture(scope="module")
def tilted():
    return rg.RigidRotor(**{**EXAMPLE, "polarizability": _tilted_alpha()})


def _errors(rotor, a, b):
    """(max relative energy error at any sample, max |R entry| error) of run a against b."""
    ea, eb = rg.energy(rotor, *a), rg.energy(rotor, *b)
    de = np.max(np.abs(ea - eb) / eb)
    dR = np.max(np.abs(rg.rotation_matrix(a[0]) - rg.rotation_matrix(b[0])))
    return float(de), float(dR)


# --------------------------------------------------------------------------------------------
# the sub-flows
# --------------------------------------------------------------------------------------------


def test_kick_matches_model_and_reverses():
    """kick_exact is models.rigid.feedback_kick (forward), and the negative-time kick (the
    compositions' negative weights) undoes the forward one, with and without modulation bounds."""
    rng = np.random.default_rng(5)
    for _ in range(50):
        pi, tau = rng.normal(size=3), rng.normal(size=3)
        c = 0.4 * rng.normal(size=3)
        for bounds in ((0.0, math.inf), (0.5, 1.5), (0.9, 1.1)):
            F = kick_exact(1.0 + c @ pi, c @ tau, 0.7, *bounds)
            ref = rg.feedback_kick(pi, tau, c, 0.7, bounds)
            assert np.max(np.abs(pi + tau * F - ref)) < 1e-13
            p1 = pi + tau * F
            back = kick_exact(1.0 + c @ p1, c @ tau, -0.7, *bounds)
            assert np.max(np.abs(p1 + tau * back - pi)) < 1e-12


def test_drift_sequence_is_exact_for_a_symmetric_top():
    """Two equal moments: the Casimir part and a single axis rotation are left (exact free
    symmetric top); an asymmetric body keeps the composed two-axis remainder."""
    sym = rg.RigidRotor.from_symmetric_top(1.041e-31, 2.974e-32, 2.5e-19)
    inv_r, axes, _ = drift_sequence(sym)
    assert inv_r == 1.0 / 1.041e-31 and axes.tolist() == [2]
    inv_r, axes, cf = drift_sequence(rg.RigidRotor(**EXAMPLE), "casimir-strang")
    assert inv_r == 1.0 / 0.8e-31 and axes.tolist() == [0, 2, 0]
    assert np.isclose(cf[0], 0.25 * (1 / 1.0e-31 - 1 / 0.8e-31))


def test_balanced_plan_cancels_the_cubes():
    """casimir-balanced (the default): Strang in each drift of blanes-moan-6, a triple jump in its
    two largest drifts, and the sum of the cubes of all Strang pieces of a step is zero; a
    composition with merged drifts falls back to casimir-yoshida-4 in every drift."""
    rotor = rg.RigidRotor(**EXAMPLE)
    a = np.array(DEFAULT_COMPOSITION.drift)
    _, axes, cf, lens = drift_plan(rotor, BALANCED, DEFAULT_COMPOSITION)
    big = np.abs(a) == np.max(np.abs(a))
    assert np.all(lens[big] == 7) and np.all(lens[~big] == 3) and np.all(axes[:, 1] == 2)
    unit = cf[~big][0, 1]  # the inner axis's coefficient of a single Strang piece (weight 1)
    cubes = 0.0
    for i in range(a.size):
        pieces = cf[i, 1 : lens[i] : 2] / unit  # inner-axis entries: the Strang piece weights
        assert np.isclose(pieces.sum(), 1.0)
        cubes += a[i] ** 3 * np.sum(pieces**3)
    assert abs(cubes) < 1e-14 * np.sum(np.abs(a) ** 3)
    merged = COMPOSITIONS["kahan-li-6"]
    _, axes2, _, lens2 = drift_plan(rotor, BALANCED, merged)
    assert np.all(lens2 == 7)


# --------------------------------------------------------------------------------------------
# against the reference route
# --------------------------------------------------------------------------------------------

# (signal, chi, schedule, body): weak (chi R^2 kT/(J w) ~ 1e-3 .. 3e-2) and strong (~0.3-3)
CASES = [
    ("xi", 1e8, (), "example"),
    ("eta", 1e8, (), "example"),
    ("zeta", 1e8, (), "example"),
    ("py", 1e7, (), "example"),
    ("pz", 1e7, (), "example"),
    ("xi+eta+zeta", 1e9, (), "example"),
    ("xi+eta+zeta", 1e7, ((1.5e-4, 1e9), (3.5e-4, 1e10)), "example"),
    ("xi+eta+zeta", 1e8, (), "tilted"),
]


@pytest.mark.parametrize("signal,chi,schedule,body", CASES)
def test_default_method_matches_reference(signal, chi, schedule, body, example, tilted):
    """Default method (blanes-moan-6, casimir-balanced drift, default step rule) vs DOP853 over
    0.5 ms: energy within 1e-6 relative at every sample, rotation-matrix entries within 1e-6."""
    rotor = example if body == "example" else tilted
    fb = rg.RigidFeedback(signal, chi, schedule)
    q0, pi0 = rg.thermal_states(rotor, [3], 21, 300.0)
    times = np.linspace(0.0, 5e-4, 26)
    fast = integrate_rigid_fast(rotor, fb, q0, pi0, times)
    ref = integrate_rigid(rotor, q0, pi0, times, fb)
    de, dR = _errors(rotor, fast, ref)
    assert de < 1e-6 and dR < 1e-6, (de, dR)
    if schedule:  # the schedule's chi = 1e10 cools
        eps = rg.energy(rotor, *ref)[0]
        assert eps[-1] < 0.5 * eps[0]


@pytest.mark.parametrize("signal,chi,schedule,body", [CASES[0], CASES[5], CASES[6], CASES[7]])
def test_exact_drift_matches_reference(signal, chi, schedule, body, example, tilted):
    """kinetic="exact" (the drift is the exact free rotation, .rigid_exact) at the default method
    and step vs DOP853 over 0.5 ms: the default's gates, energy within 1e-6 relative at every
    sample, rotation-matrix entries within 1e-6."""
    rotor = example if body == "example" else tilted
    fb = rg.RigidFeedback(signal, chi, schedule)
    q0, pi0 = rg.thermal_states(rotor, [3], 21, 300.0)
    times = np.linspace(0.0, 5e-4, 26)
    fast = integrate_rigid_fast(rotor, fb, q0, pi0, times, kinetic=EXACT)
    ref = integrate_rigid(rotor, q0, pi0, times, fb)
    de, dR = _errors(rotor, fast, ref)
    assert de < 1e-6 and dR < 1e-6, (de, dR)


def test_modulation_bound_converges(example):
    """An engaged modulation limit: each kick is exact (crossings of the bound resolved), but m(t)
    has kinks there, so the composition loses its order: at the default step (13 per period here)
    the energy error over 0.2 ms is ~1e-4, at 256 steps per period ~2e-6 (docs/integrator.md).
    Asserted: the limit is reached, and at 256 steps per period energy within 1e-5 and R entries
    within 5e-6 of DOP853."""
    fb = rg.RigidFeedback("xi+eta+zeta", 3e9, max_modulation=0.05)
    q0, pi0 = rg.thermal_states(example, [4], 21, 300.0)
    times = np.linspace(0.0, 2e-4, 11)
    ref = integrate_rigid(example, q0, pi0, times, fb)
    R = rg.rotation_matrix(ref[0][0])
    m = rg.modulation(example, R, ref[1][0], fb.signal, 3e9)
    assert np.any(np.abs(m - 1) > 0.05)  # the bound is reached
    fine = integrate_rigid_fast(example, fb, q0, pi0, times, steps_per_period=256)
    de, dR = _errors(example, fine, ref)
    assert de < 1e-5 and dR < 5e-6, (de, dR)


def test_mean_energy_drift_uncooled(example):
    """An uncooled asymmetric thermal ensemble: mean-energy change < 1e-6 over 20 ms."""
    q0, pi0 = rg.thermal_states(example, range(128), 8, 300.0)
    times = np.linspace(0.0, 2e-2, 11)
    q, pi = integrate_rigid_fast(example, None, q0, pi0, times)
    E = rg.energy(example, q, pi).mean(axis=0)
    assert abs(E[-1] / E[0] - 1) < 1e-6
    assert np.max(np.abs(E / E[0] - 1)) < 1e-6


# --------------------------------------------------------------------------------------------
# the symmetric top
# --------------------------------------------------------------------------------------------


@pytest.mark.parametrize("signal,chi", [("none", 0.0), ("xi+eta", 1e8)])
def test_symmetric_body_matches_symmetric_top_engine(signal, chi):
    """A rigid body with two equal moments (RigidRotor.from_symmetric_top) follows the
    symmetric-top fast engine: energy within 1e-6 (relative) and the long axis within 1e-6 over
    the same 0.5 ms run."""
    theta = 3 * math.pi / 32
    trap = Trap(angular_frequency=2.19e6, ellipticity=theta)
    from nanorotor.feedback import Feedback
    from nanorotor.thermal import thermal_states as sym_thermal_states

    system = System(trap=trap, feedback=Feedback(signal, chi))
    I_x, I_z = system.inertia_perp, system.inertia_axial
    rotor = rg.RigidRotor.from_symmetric_top(I_x, I_z, system.depth, theta, system.feedback_length)
    n0, L0 = sym_thermal_states(system, range(4), 17).to_vector(system)
    # a body orientation with R e_z = n0 and pi = R^T L0
    R0 = np.empty((4, 3, 3))
    for k, n in enumerate(n0):
        a = np.cross(n, [1.0, 0.0, 0.0] if abs(n[0]) < 0.9 else [0.0, 1.0, 0.0])
        a /= np.linalg.norm(a)
        R0[k] = np.stack([a, np.cross(n, a), n], axis=1)
    q0 = rg.quaternion_from_matrix(R0)
    pi0 = np.einsum("kji,kj->ki", R0, L0)
    times = np.linspace(0.0, 5e-4, 26)
    # the same step in both engines (the general engine's rate rule asks for more steps for
    # these states than the symmetric top's libration rule; the engines, not the rules, are
    # compared here)
    spp = 20
    n_s, L_s = integrate_vector(system, n0, L0, times, steps_per_period=spp)
    q, pi = integrate_rigid_fast(
        rotor, rg.RigidFeedback(signal, chi), q0, pi0, times, steps_per_period=spp
    )
    R = rg.rotation_matrix(q)
    eps = rg.energy(rotor, q, pi)
    eps_s = energy_vector(n_s, L_s, I_x, system.depth, theta)
    assert np.max(np.abs(eps - eps_s) / eps_s) < 1e-6
    assert np.max(np.abs(R[..., 2] - n_s)) < 1e-6


def test_shot_noise_reduces_to_symmetric_top():
    """For a symmetric top, the tensor formula is nanorotor.noise.shot_noise_diffusion (lab frame,
    any axis) and the heating rate is shot_noise_heating_rate."""
    p = Dumbbell(85e-9, 2000.0, 1.458)
    a_x, a_z = (complex(a).real for a in p.polarizability)
    rng = np.random.default_rng(2)
    for theta in (0.0, 0.2, 0.6):
        trap = Trap(ellipticity=theta)
        e0 = sym_noise.effective_field_amplitude(p, trap)
        rotor = rg.RigidRotor(
            (p.moment_of_inertia_perp,) * 2 + (p.moment_of_inertia_axial,),
            (a_x, a_x, a_z),
            e0,
            theta,
        )
        for _ in range(4):
            q = rg.normalize_quaternion(rng.normal(size=4))
            R = rg.rotation_matrix(q)
            D = rigid_shot_noise_diffusion(rotor, trap.wavelength, R, frame="lab")
            D_sym = sym_noise.shot_noise_diffusion(p, trap, R[:, 2])
            assert np.max(np.abs(D - D_sym)) < 1e-12 * np.max(np.abs(D_sym))
        rate = rigid_shot_noise_heating_rate(rotor, trap.wavelength)
        assert math.isclose(rate, sym_noise.shot_noise_heating_rate(p, trap), rel_tol=1e-12)
    assert symmetric_top_damping(3.0, 1.0) == (3.0, 3.0, 1.0)


# --------------------------------------------------------------------------------------------
# noise in the kernel
# --------------------------------------------------------------------------------------------


def _at_rest(rotor, n):
    q = np.tile(rg.quaternion_from_matrix(rg.equilibrium_rotations(rotor)[0]), (n, 1))
    return q, np.zeros((n, 3))


def test_gas_reaches_equipartition_per_axis(example):
    """Gas only, Gamma = (2, 3, 5)e4 /s per body axis, from rest: from 8/Gamma_min on, each axis
    holds <pi_i^2 / I_i> = k_B T_gas and <eps> is the canonical mean, within 4 standard errors
    (5 samples 0.2 ms apart per trajectory, independent: exp(-2 Gamma_min 0.2 ms) = 3e-4)."""
    N, T = 1024, 300.0
    nz = RigidNoise(gas_damping=(2e4, 3e4, 5e4), gas_temperature=T)
    q0, pi0 = _at_rest(example, N)
    times = np.linspace(0.0, 1.2e-3, 7)
    q, pi = integrate_rigid_fast(
        example, None, q0, pi0, times, noise=nz, rng_state=noise_rng_states(11, range(N))
    )
    q, pi = q[:, 2:].reshape(-1, 4), pi[:, 2:].reshape(-1, 3)
    x = pi**2 / (example.inertia * sc.k * T)
    se = x.std(axis=0, ddof=1) / math.sqrt(x.shape[0])
    assert np.all(np.abs(x.mean(axis=0) - 1.0) < 4 * se), (x.mean(axis=0), se)
    assert np.all(se < 0.03)  # the test can tell a few per cent
    eps = rg.energy(example, q, pi)
    canon = (rg.canonical_mean_potential(example, T) + 1.5 * sc.k * T) / sc.k
    se_eps = eps.std(ddof=1) / math.sqrt(eps.size)
    assert abs(eps.mean() - canon) < 4 * se_eps, (eps.mean(), canon, se_eps)


@pytest.mark.parametrize("body", ["example", "tilted"])
def test_shot_noise_heating_rate(body, example, tilted):
    """Shot noise only, from rest at equilibrium: <eps>(t) = rate t with the rate of
    rigid_shot_noise_heating_rate (the displacements stay tiny), within 4 standard errors."""
    rotor = example if body == "example" else tilted
    N, lam = 1024, 1550e-9
    q0, pi0 = _at_rest(rotor, N)
    times = np.linspace(0.0, 2e-4, 3)
    q, pi = integrate_rigid_fast(
        rotor,
        None,
        q0,
        pi0,
        times,
        noise=RigidNoise(wavelength=lam),
        rng_state=noise_rng_states(12, range(N)),
    )
    eps = rg.energy(rotor, q[:, -1], pi[:, -1])
    rate = rigid_shot_noise_heating_rate(rotor, lam)
    se = eps.std(ddof=1) / math.sqrt(N)
    assert rate > 0
    assert abs(eps.mean() - rate * times[-1]) < 4 * se, (eps.mean() / times[-1], rate)
    assert se < 0.1 * rate * times[-1]  # the test can tell


# --------------------------------------------------------------------------------------------
# reproducibility
# --------------------------------------------------------------------------------------------


@pytest.mark.parametrize("kinetic", [None, EXACT])
def test_chunks_threads_and_continuation_are_bitwise(example, kinetic):
    """Gas, shot noise and feedback: results are bitwise the same for any chunking of the
    ensemble, for 1 or 2 threads, and when a run is continued from its last sample (default
    and exact drift)."""
    N = 70
    fb = rg.RigidFeedback("xi+eta+zeta", 1e8)
    nz = RigidNoise(gas_damping=(1e3, 2e3, 3e3), wavelength=1550e-9)
    q0, pi0 = rg.thermal_states(example, range(N), 5, 300.0)
    times = np.linspace(0.0, 6e-5, 7)
    # the step follows from the whole ensemble's rate bound: every chunk gets the same
    eps_max = float(np.max(rg.energy(example, q0, pi0))) * sc.k
    max_rate = rigid_rate_bound(example, eps_max, times[-1], nz, N)

    def run(idx, t, q, p, workers):
        return integrate_rigid_fast(
            example,
            fb,
            q,
            p,
            t,
            noise=nz,
            rng_state=noise_rng_states(9, idx),
            workers=workers,
            kinetic=kinetic,
            max_rate=max_rate,
        )

    whole = run(np.arange(N), times, q0, pi0, 2)
    one = run(np.arange(N), times, q0, pi0, 1)
    parts = [run(np.arange(a, b), times, q0[a:b], pi0[a:b], 2) for a, b in ((0, 33), (33, N))]
    for k in range(2):
        assert np.array_equal(whole[k], one[k])
        assert np.array_equal(whole[k], np.concatenate([p[k] for p in parts]))
    rng = noise_rng_states(9, np.arange(N))
    kw = dict(noise=nz, workers=2, kinetic=kinetic, max_rate=max_rate)
    a = integrate_rigid_fast(example, fb, q0, pi0, times[:4], rng_state=rng, **kw)
    b = integrate_rigid_fast(example, fb, a[0][:, -1], a[1][:, -1], times[3:], rng_state=rng, **kw)
    # the same steps and random numbers; dt from the sliced times may differ in the last bit
    assert np.max(np.abs(b[0] - whole[0][:, 3:])) < 1e-12
    assert np.max(np.abs(b[1] - whole[1][:, 3:])) < 1e-9 * np.max(np.abs(whole[1]))


def test_every_kinetic_splitting_runs_and_converges(example):
    """Each named kinetic splitting, and the exact drift, is consistent: at 40 steps per period it
    agrees with DOP853 over 50 us to within its order (the default and the exact drift to
    1e-9)."""
    q0, pi0 = rg.thermal_states(example, [1], 3, 300.0)
    times = np.linspace(0.0, 5e-5, 3)
    ref = integrate_rigid(example, q0, pi0, times)
    for name in (*KINETIC_SPLITTINGS, BALANCED, EXACT):
        out = integrate_rigid_fast(example, None, q0, pi0, times, steps_per_period=40, kinetic=name)
        de, dR = _errors(example, out, ref)
        fourth = name in ("casimir-yoshida-4", BALANCED, EXACT)
        assert dR < (1e-9 if fourth else 1e-5), (name, de, dR)


# --------------------------------------------------------------------------------------------
# the rate rule of the step (issue 22): hot and fast-spinning states
# --------------------------------------------------------------------------------------------


def _tilted_state(rotor, tilt, axis, rates):
    from scipy.spatial.transform import Rotation

    ax = np.asarray(axis, float) / np.linalg.norm(axis)
    R = Rotation.from_rotvec(tilt * ax).as_matrix() @ rg.equilibrium_rotations(rotor)[0]
    return rg.quaternion_from_matrix(R)[None], (rotor.inertia * np.asarray(rates, float))[None]


def test_rate_rule_meets_the_gate_for_a_fast_spinning_body():
    """The issue's spinning body (moments 1.0, 0.8, 0.3 e-31, linear light, 0.44 rad from
    equilibrium, body rates (8e5, -6e5, 1e6) rad/s): today's libration rule (max_rate=0) errs
    by 1.7e-4 in R over 0.5 ms; the rate rule (max_rate=None: the bound from the state) is
    within 1e-6 of DOP853, and so is the exact drift with its own rate step."""
    rotor = rg.RigidRotor(**{**EXAMPLE, "ellipticity": 0.0})
    q0, pi0 = _tilted_state(rotor, 0.44, [1.0, 2.0, 3.0], [8e5, -6e5, 1e6])
    times = np.linspace(0.0, 5e-4, 26)
    ref = integrate_rigid(rotor, q0, pi0, times)
    before = integrate_rigid_fast(rotor, None, q0, pi0, times, max_rate=0.0)
    assert _errors(rotor, before, ref)[1] > 1e-5
    for kinetic in (None, EXACT):
        de, dR = _errors(
            rotor,
            integrate_rigid_fast(rotor, None, q0, pi0, times, kinetic=kinetic, max_rate=None),
            ref,
        )
        assert de < 1e-6 and dR < 1e-6, (kinetic, de, dR)


def test_rate_rule_meets_the_gate_for_hot_and_tilted_states(example):
    """A 3000 K state (10x thermal) with feedback, and the example tilted 0.2 rad at rest:
    within 1e-6 of DOP853 in eps and R over 0.5 ms with the rate rule (max_rate=None: the
    bound from the state; the libration rule alone: 1.9e-6 for the tilted state)."""
    fb = rg.RigidFeedback("xi+eta+zeta", 1e8)
    q0, pi0 = rg.thermal_states(example, [1], 5, 3000.0)
    times = np.linspace(0.0, 5e-4, 26)
    de, dR = _errors(
        example,
        integrate_rigid_fast(example, fb, q0, pi0, times, temperature=3000.0, max_rate=None),
        integrate_rigid(example, q0, pi0, times, fb),
    )
    assert de < 1e-6 and dR < 1e-6, (de, dR)
    q0, pi0 = _tilted_state(example, 0.2, [1.0, 2.0, 3.0], [0.0, 0.0, 0.0])
    ref = integrate_rigid(example, q0, pi0, times)
    assert (
        _errors(example, integrate_rigid_fast(example, None, q0, pi0, times, max_rate=0.0), ref)[1]
        > 1e-6
    )
    de, dR = _errors(
        example, integrate_rigid_fast(example, None, q0, pi0, times, max_rate=None), ref
    )
    assert de < 1e-6 and dR < 1e-6, (de, dR)


def test_rate_rule_binds_only_when_rotation_is_fast(example):
    """The rate rule leaves the libration rule's step as it is (bitwise) while the rotation per
    step at the bound is below RATE_STEP (a cold ensemble, a body at rest); it raises the steps
    as the bound grows; steps_per_period overrides it; a run that outgrows its bound warns."""
    from nanorotor.integrators.fast_rigid import rigid_step
    from nanorotor.integrators.step_rule import (
        RATE_STEP_EXACT,
        RATE_STEP_SPLIT,
        rate_limited_steps,
        thermal_energy_bound,
    )

    fb = rg.RigidFeedback("xi+eta+zeta", 1e8)
    today = rigid_step(example, fb, 1e-6)
    cold = rigid_rate_bound(example, thermal_energy_bound(3.0, 1000, 6))
    assert rigid_step(example, fb, 1e-6, max_rate=cold) == today
    assert rigid_step(example, fb, 1e-6, max_rate=0.0) == today
    assert rate_limited_steps(13, 3.69e6, 1e3, RATE_STEP_SPLIT) == 13
    w = max(rg.libration_frequencies(example))
    for rate, step in ((2e6, RATE_STEP_SPLIT), (2e6, RATE_STEP_EXACT), (5e6, RATE_STEP_SPLIT)):
        kin = EXACT if step == RATE_STEP_EXACT else None
        dt, _ = rigid_step(example, fb, 1e-6, max_rate=rate, kinetic=kin)
        assert rate * dt <= step * (1 + 1e-9) and rate * dt > 0.9 * step
        assert dt < today[0]
    assert rigid_step(example, fb, 1e-6, steps_per_period=13, max_rate=5e6) == today
    assert 2 * math.pi / (w * today[0]) >= 13
    q0, pi0 = rg.thermal_states(example, [0], 5, 300.0)
    with pytest.warns(RuntimeWarning, match="rate bound"):
        integrate_rigid_fast(example, None, q0, pi0, np.linspace(0, 2e-5, 3), max_rate=1e3)


def test_config_rate_bound_is_the_whole_ensembles():
    """Through a config the rate bound follows from the config (thermal: run.trajectories
    canonical states), not from a chunk's states: any chunk gives the same numbers."""
    from nanorotor.config import parse_config
    from nanorotor.ensemble import rigid_max_rate, trajectory_observables
    from nanorotor.integrators.step_rule import thermal_energy_bound

    data = {
        "particle": {
            "shape": "rigid",
            "mass": "2.06e-17 kg",
            "moments_of_inertia": list(EXAMPLE["moments_of_inertia"]),
            "polarizability": list(EXAMPLE["polarizability"]),
            "feedback_length": "85 nm",
        },
        "trap": {"field_amplitude": "1.4e7 V/m", "ellipticity": 0.39},
        "run": {"trajectories": 50, "duration": "10 us", "seed": 4, "step_rule": "any-state"},
        "output": {"sample_interval": "2 us", "variables": ["quaternion"]},
    }
    cfg = parse_config(data, "(test)")
    s = cfg.system()
    e = thermal_energy_bound(300.0, 50, 6)
    assert rigid_max_rate(cfg, s) == pytest.approx(math.sqrt(2 * e / 0.3e-31), rel=1e-12)
    # the default step rule (run.step_rule unset: "libration") leaves the rate rule off
    default = parse_config({**data, "run": {**data["run"], "step_rule": "libration"}})
    assert rigid_max_rate(default, s) == 0.0
    whole = trajectory_observables(cfg, np.arange(3))["quaternion"]
    one = trajectory_observables(cfg, np.array([2]))["quaternion"]
    assert np.array_equal(whole[2:], one)
