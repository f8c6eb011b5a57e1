"""The general body's SDE reference route (integrators/reference_rigid_sde.py, issue 22): every
claim by a second route. Noiseless it is RK4 of the DOP853 route's equations (fourth order
against reference_rigid); with gas alone the ensemble reaches equipartition per body axis and
the canonical mean energy (quadrature); with shot noise alone it heats at
RigidSystem.shot_noise_heating_rate; with both and feedback it agrees with the fast kernel
(a different splitting, noise factorisation and generator); trajectory k's numbers do not depend
on the chunk it is run in; and a config runs it end to end. Statistical checks: 4 standard errors
(SE), fixed seeds, and a bound on the SE so that each test can tell."""

from __future__ import annotations

import math

import numpy as np
import pytest
import xarray as xr
from scipy import constants as sc
from scipy.spatial.transform import Rotation

import nanorotor
from nanorotor.config import parse_config
from nanorotor.ensemble import initial_states
from nanorotor.integrators.fast_rigid import integrate_rigid_fast
from nanorotor.integrators.reference_rigid import integrate_rigid
from nanorotor.integrators.reference_rigid_sde import integrate_rigid_sde, rigid_drift
from nanorotor.models import rigid as rg
from nanorotor.rigid_system import RigidParticle, RigidSystem
from nanorotor.streams import noise_rng_states
from nanorotor.system import Environment
from nanorotor.trap import Trap

EXAMPLE = rg.EXAMPLE_BODY  # libration 1.19e6, 3.69e6, 2.64e6 rad/s; period 1.70 us
TILT = Rotation.from_rotvec([0.25, -0.4, 0.3]).as_matrix()


def _system(tilted=False, feedback=None, environment=None, damping=None) -> RigidSystem:
    """The issue's example body (alpha axes optionally tilted off the principal axes of
    inertia) as a RigidSystem."""
    alpha = np.diag(EXAMPLE["polarizability"])
    if tilted:
        alpha = TILT @ alpha @ TILT.T
    particle = RigidParticle.from_tensors(
        2.06e-17, EXAMPLE["moments_of_inertia"], alpha, EXAMPLE["feedback_length"]
    )
    trap = Trap(electric_field=EXAMPLE["field_amplitude"], ellipticity=EXAMPLE["ellipticity"])
    return RigidSystem(
        particle,
        trap,
        feedback or rg.RigidFeedback(),
        300.0,
        environment or Environment(),
        damping,
    )


def _at_rest(rotor, n):
    q = np.tile(rg.quaternion_from_matrix(rg.equilibrium_rotations(rotor)[0]), (n, 1))
    return q, np.zeros((n, 3))


def _se(x, axis=0):
    return x.std(axis=axis, ddof=1) / math.sqrt(x.shape[axis])


# --------------------------------------------------------------------------------------------
# (a) noise off: the deterministic drift and its RK4 against DOP853
# --------------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    "feedback",
    [
        rg.RigidFeedback("xi+eta+zeta", 1e9, ((1.1e-6, 1e10),)),
        rg.RigidFeedback("py+pz", 3e9, max_modulation=0.2),
        rg.RigidFeedback("zeta", 1e10),
        rg.RigidFeedback("xi+eta", 3e10, clip_modulation=False),
        rg.RigidFeedback(),
    ],
    ids=["schedule", "clipped", "zeta", "unclipped", "none"],
)
def test_drift_is_the_models_rhs_plus_damping(feedback):
    """rigid_drift on a batch equals models.rigid.rhs state by state (to 1e-13 of its scale),
    with -Gamma_k pi_k added; the clipped case has states on both sides of the clip, the
    unclipped one (clip_modulation = False) states with m < 0."""
    rotor = _system(tilted=True).rotor
    rng = np.random.default_rng(4)
    q = rng.normal(size=(40, 4))  # not normalised: q' is linear in q, R from q/|q|
    pi = rng.normal(size=(40, 3)) * 3e-26 * np.sqrt(rotor.inertia / 1e-31)
    gamma = np.array([1e3, 2e3, 5e3])
    for t in (0.0, 2e-6):
        chi = float(feedback.strength_at(t))
        dq, dpi = rigid_drift(rotor, feedback, chi, gamma, q, pi)
        want = np.array([rg.rhs(t, y, rotor, feedback) for y in np.hstack([q, pi])])
        want[:, 4:] -= gamma * pi
        assert np.max(np.abs(dq - want[:, :4])) < 1e-13 * np.max(np.abs(want[:, :4]))
        assert np.max(np.abs(dpi - want[:, 4:])) < 1e-13 * np.max(np.abs(want[:, 4:]))
    if not feedback.clip_modulation:
        R = rg.rotation_matrix(q)
        m = rg.modulation(rotor, R, pi, feedback.signal, 3e10, feedback.clip_bounds())
        assert np.any(m < 0) and np.any(m > 0)
    if feedback.max_modulation is not None:
        R = rg.rotation_matrix(q)
        m = rg.modulation(rotor, R, pi, feedback.signal, 3e9, feedback.clip_bounds())
        assert np.any(m == 0.8) and np.any(m == 1.2) and np.any((m > 0.8) & (m < 1.2))


@pytest.mark.parametrize("clipped", [False, True], ids=["schedule", "clipped"])
def test_noiseless_matches_dop853_at_fourth_order(clipped):
    """Noise off, xi+eta+zeta feedback with chi 1e9 -> 2e9 -> 4e9 at 2.1 and 4.3 us (between
    samples), 3 thermal states (300 K), 6 us (3.5 periods of the fastest libration): against
    reference_rigid (DOP853, ~1e-12) at 100 and 200 steps per period. Unclipped (m within
    0.19-1.94) the error falls as h^4: max relative energy error 1.31e-6, 8.3e-8, 5.3e-9 and
    rotation entries 2.0e-7, 1.2e-8, 7.8e-10 at 100, 200, 400 steps (ratios 15.6-16.0);
    asserted at 200: 3e-7 / 3e-8, and ratio > 12. With max_modulation = 0.5 engaged (m at the
    bounds) the kinks of the clip cost RK4 its order: 2.1e-5, 8.4e-6, 1.2e-6 (energy) and
    4.9e-6, 1.2e-6, 2.5e-7 (rotation), ratios 2.5-6.8; asserted below 5e-5 / 5e-6 at 200 and
    falling with h."""
    sched = ((2.1e-6, 2e9), (4.3e-6, 4e9))
    fb = rg.RigidFeedback("xi+eta+zeta", 1e9, sched, 0.5 if clipped else None)
    s = _system(feedback=fb)
    q0, pi0 = rg.thermal_states(s.rotor, range(3), 2, 300.0)
    t = np.linspace(0.0, 6e-6, 7)
    qr, pr = integrate_rigid(s.rotor, q0, pi0, t, fb)
    er, Rr = rg.energy(s.rotor, qr, pr), rg.rotation_matrix(qr)
    errs = {}
    for spp in (100, 200):
        q, pi = integrate_rigid_sde(s, q0, pi0, t, seed=0, indices=range(3), steps_per_period=spp)
        de = float(np.max(np.abs(rg.energy(s.rotor, q, pi) - er) / er))
        dR = float(np.max(np.abs(rg.rotation_matrix(q) - Rr)))
        errs[spp] = (de, dR)
    if clipped:
        m = rg.modulation(s.rotor, Rr, pr, fb.signal, 1e10, fb.clip_bounds())
        assert np.any(m == 0.5) or np.any(m == 1.5)  # the clip is engaged
        assert errs[200][0] < 5e-5 and errs[200][1] < 5e-6
        assert errs[200][0] < errs[100][0] and errs[200][1] < errs[100][1]
    else:
        assert errs[200][0] < 3e-7 and errs[200][1] < 3e-8, errs
        assert errs[100][1] / errs[200][1] > 12 and errs[100][0] / errs[200][0] > 12, errs


# --------------------------------------------------------------------------------------------
# (b) gas only: equipartition per body axis and the canonical mean energy
# --------------------------------------------------------------------------------------------


def test_gas_relaxes_to_equipartition_per_axis():
    """Gas only, Gamma = (3, 4, 5)e5 /s about body x, y, z at T_gas = 600 K, 512 states from rest
    at equilibrium, 100 steps per period: from 7/Gamma_min = 23 us on (a remnant of e^-7 = 1e-3
    of the start), 21 samples 1 us apart per trajectory, their time averages independent
    across trajectories: <pi_k^2 / (I_k k_B T_gas)> = 1 per axis (each kinetic term at
    k_B T_gas/2) and <eps> = the canonical <U - U_min> + (3/2) k_B T_gas (quadrature,
    canonical_mean_potential), within 4 SE (SE ~2.3 %; the damping-as-drift bias of the
    stationary variance, Gamma_k h = 0.51, 0.68, 0.85 %, is below it). Measured: 0.962,
    0.969, 1.012 (SE 0.022, 0.019, 0.022), <eps> = 1816 K (SE 22) against 1861.9 K; with 4096
    other states 1.014, 1.018, 1.002 (SE 0.008, 0.007, 0.007), 1879 K (SE 8)."""
    T, N = 600.0, 512
    gamma = (3e5, 4e5, 5e5)
    s = _system(environment=Environment(pressure=1.0, gas_temperature=T), damping=gamma)
    assert s.noise.gas and not s.noise.shot
    q0, pi0 = _at_rest(s.rotor, N)
    t0 = 7.0 / min(gamma)
    t = np.arange(0.0, t0 + 20.5e-6, 1e-6)
    q, pi = integrate_rigid_sde(s, q0, pi0, t, seed=3, indices=range(N), steps_per_period=100)
    assert max(gamma) * s.period / 100 < 0.0086
    sel = t >= t0
    x = (pi[:, sel] ** 2 / (s.rotor.inertia * sc.k * T)).mean(axis=1)  # (N, 3)
    se = _se(x)
    assert np.all(np.abs(x.mean(axis=0) - 1.0) < 4 * se), (x.mean(axis=0), se)
    assert np.all(se < 0.03)
    eps = rg.energy(s.rotor, q[:, sel], pi[:, sel]).mean(axis=1)
    canon = (rg.canonical_mean_potential(s.rotor, T) + 1.5 * sc.k * T) / sc.k
    assert abs(eps.mean() - canon) < 4 * _se(eps), (eps.mean(), canon, _se(eps))
    assert _se(eps) < 0.03 * canon


# --------------------------------------------------------------------------------------------
# (c) shot noise only: the heating rate at equilibrium
# --------------------------------------------------------------------------------------------


@pytest.mark.parametrize("tilted", [False, True], ids=["example", "tilted"])
def test_shot_noise_heats_at_the_formula_rate(tilted):
    """Shot noise only (lambda = 1550 nm), no gas, 1536 states from rest at equilibrium,
    10 us at 50 steps per period: <eps>(t)/t = RigidSystem.shot_noise_heating_rate within 4 SE
    (the states stay within ~1e-6 K of the minimum, where D_shot(q) is its equilibrium value;
    the Euler increment adds exactly sum_k 2 h D_kk / (2 I_k) a step). The tilted alpha has a
    full D_body (off-diagonal terms). Measured: 0.4320 K/s (SE 0.0081) against 0.4258 K/s;
    tilted 0.4962 (SE 0.0094) against 0.4957 K/s."""
    N, T = 1536, 10e-6
    s = _system(tilted=tilted, environment=Environment(shot_noise=True))
    assert s.noise.shot and not s.noise.gas
    rate = s.shot_noise_heating_rate
    assert rate > 0
    q0, pi0 = _at_rest(s.rotor, N)
    q, pi = integrate_rigid_sde(
        s, q0, pi0, np.array([0.0, T]), seed=8, indices=range(N), steps_per_period=50
    )
    x = rg.energy(s.rotor, q[:, -1], pi[:, -1]) / T
    assert abs(x.mean() - rate) < 4 * _se(x), (x.mean(), _se(x), rate)
    assert _se(x) < 0.03 * rate


# --------------------------------------------------------------------------------------------
# (d) the fast kernel against the SDE reference
# --------------------------------------------------------------------------------------------


def test_fast_kernel_agrees_with_the_sde_reference():
    """Gas (Gamma = (3, 5, 8)e4 /s, 300 K), shot noise and xi+eta+zeta feedback (chi = 1e9) on
    the tilted body, 256 states from rest, 16 us: at each of 4 samples, <eps> and the mean
    kinetic energy about each body axis of integrate_rigid_fast (default step, exact OU and
    Cholesky kicks, xoshiro256+) and of the SDE reference (100 steps per period, damping as
    drift, eigen square root, PCG64) agree within 4 combined SE (the noises are independent);
    the heating from rest is > 20 SE (per axis > 8 SE), so the comparison can tell. Measured
    at 16 us: <eps> 273.4 (SE 8.1) vs 251.7 K (SE 7.4); the 16 differences / combined SE
    within -2.55 .. 1.99."""
    N = 256
    s = _system(
        tilted=True,
        feedback=rg.RigidFeedback("xi+eta+zeta", 1e9),
        environment=Environment(pressure=1.0, gas_temperature=300.0, shot_noise=True),
        damping=(3e4, 5e4, 8e4),
    )
    q0, pi0 = _at_rest(s.rotor, N)
    t = np.linspace(0.0, 16e-6, 5)
    qr, pr = integrate_rigid_sde(s, q0, pi0, t, seed=31, indices=range(N), steps_per_period=100)
    qf, pf = integrate_rigid_fast(
        s.rotor,
        s.feedback,
        q0,
        pi0,
        t,
        noise=s.noise,
        rng_state=noise_rng_states(31, range(N)),
        workers=1,
    )

    def stats(q, pi):
        kin = pi**2 / (2.0 * s.rotor.inertia * sc.k)  # (N, S, 3)
        return np.concatenate([rg.energy(s.rotor, q, pi)[..., None], kin], axis=-1)[:, 1:]

    a, b = stats(qr, pr), stats(qf, pf)
    diff = a.mean(axis=0) - b.mean(axis=0)
    se = np.sqrt(_se(a) ** 2 + _se(b) ** 2)
    assert np.all(np.abs(diff) < 4 * se), diff / se
    assert a.mean(axis=0)[-1, 0] > 20 * _se(a)[-1, 0]
    assert np.all(a.mean(axis=0)[-1, 1:] > 8 * _se(a)[-1, 1:])


# --------------------------------------------------------------------------------------------
# (e) chunking, (f) end to end through the config
# --------------------------------------------------------------------------------------------


def test_trajectories_do_not_depend_on_the_chunk():
    """Gas, shot noise, feedback with a schedule: trajectories 0..5 at once, in chunks of 3 and
    trajectory 4 alone, bitwise the same; another seed, other noise."""
    s = _system(
        feedback=rg.RigidFeedback("xi+eta+zeta", 1e9, ((0.4e-6, 3e9),)),
        environment=Environment(pressure=1.0, shot_noise=True),
        damping=(1e4, 2e4, 3e4),
    )
    q0, pi0 = rg.thermal_states(s.rotor, range(6), 9, 300.0)
    t = np.linspace(0.0, 0.9e-6, 4)
    whole = integrate_rigid_sde(s, q0, pi0, t, seed=4, indices=range(6))
    for parts in ([range(0, 3), range(3, 6)], [[4]]):
        got = [integrate_rigid_sde(s, q0[p], pi0[p], t, seed=4, indices=p) for p in parts]
        rows = np.concatenate([list(p) for p in parts])
        for i in (0, 1):
            assert np.array_equal(np.concatenate([g[i] for g in got]), whole[i][rows])
    other = integrate_rigid_sde(s, q0, pi0, t, seed=5, indices=range(6))
    assert not np.array_equal(other[1], whole[1])  # the seed selects the noise


BODY = {
    "shape": "rigid",
    "mass": "2.06e-17 kg",
    "moments_of_inertia": [1.0e-31, 0.8e-31, 0.3e-31],
    "polarizability": [3.0e-32, 3.3e-32, 4.3e-32],
    "feedback_length": "85 nm",
}
NOISY_REFERENCE = {
    "particle": BODY,
    "trap": {"field_amplitude": "1.4e7 V/m", "ellipticity": 0.39},
    "feedback": {"signal": "xi+eta+zeta", "strength": "1e9 s/m^2"},
    "environment": {"pressure": "1e-3 Torr", "rotational_damping": [1e4, 2e4, 3e4]},
    "noise": {"shot_noise": True},
    "run": {"trajectories": 4, "duration": "1 us", "seed": 6, "method": "reference"},
    "output": {"sample_interval": "0.25 us", "variables": ["energy", "quaternion"]},
}


def test_a_noisy_reference_config_runs_end_to_end(tmp_path):
    """A general body at pressure with shot noise and run.method = 'reference': the config is
    accepted (the general engine), run_ensemble writes the SDE reference's numbers (equal to
    integrate_rigid_sde on the run's initial states), and simulate gives the same Dataset for
    any chunk size (3, 2, 4)."""
    cfg = parse_config(NOISY_REFERENCE)
    assert cfg.engine == "general"
    system = cfg.system()
    assert isinstance(system, RigidSystem) and system.noise.gas and system.noise.shot
    out = nanorotor.run_ensemble(cfg, tmp_path / "r.nc", workers=1, chunk_size=3)
    with xr.open_dataset(out) as d:
        energy, quat = d.energy.values, d.quaternion.values
    q0, pi0 = initial_states(cfg, system, range(4))
    q, pi = integrate_rigid_sde(
        system, q0, pi0, cfg.sample_times(), seed=cfg.run.seed, indices=range(4)
    )
    assert np.allclose(energy, rg.energy(system.rotor, q, pi), rtol=1e-12, atol=0)
    assert np.allclose(quat, q, rtol=0, atol=1e-14)
    # (the dict: a Config of a rigid body does not survive simulate's round trip through
    # to_toml_dict, which adds the dumbbell's density and the laser's power)
    two = nanorotor.simulate(NOISY_REFERENCE, progress=False, workers=1, chunk_size=2)
    four = nanorotor.simulate(NOISY_REFERENCE, progress=False, workers=1, chunk_size=4)
    xr.testing.assert_identical(two, four)
    assert np.array_equal(two.energy.values, energy)


@pytest.mark.parametrize(
    "data, engine",
    [
        (
            {"particle": BODY, "environment": {"pressure": 1.0, "rotational_damping": [1, 1, 1]}},
            "general",
        ),
        ({"run": {"engine": "general"}, "noise": {"shot_noise": True}}, "general"),
        ({"environment": {"pressure": "1 Torr"}}, "symmetric"),
    ],
    ids=["rigid-gas", "dumbbell-forced-general-shot", "dumbbell-auto"],
)
def test_noisy_reference_is_on_both_engines(data, engine):
    """run.method = 'reference' with noise is no longer refused on the general engine (it was
    a row of engines.FEATURES); a symmetric top still takes its own engine by default."""
    cfg = parse_config({**data, "run": {**data.get("run", {}), "method": "reference"}})
    assert cfg.engine == engine
