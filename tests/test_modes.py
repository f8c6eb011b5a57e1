"""The confined libration modes in phonons (nanorotor.modes, docs/modes.md; issue 23 item 4):
every rate and the occupation checked by a second route -- a closed form, the body-frame
heating rate, or the fast engine's noise -- with its error bar stated."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from scipy import constants as sc
from typer.testing import CliRunner

import nanorotor
from nanorotor import modes
from nanorotor import noise as sym_noise
from nanorotor.cli import app
from nanorotor.config import parse_config
from nanorotor.integrators.fast_rigid import integrate_rigid_fast
from nanorotor.models import rigid as rg
from nanorotor.noise.rigid_noise import RigidNoise, rigid_shot_noise_diffusion
from nanorotor.streams import noise_rng_states

LAMBDA = 1550e-9
EXAMPLE = rg.EXAMPLE_BODY
#: the example body as a config (shape = "rigid", its tensors; E0 and theta of EXAMPLE_BODY)
EXAMPLE_CONFIG = {
    "particle": {
        "shape": "rigid",
        "mass": "2.06e-17 kg",
        "moments_of_inertia": list(EXAMPLE["moments_of_inertia"]),
        "polarizability": list(EXAMPLE["polarizability"]),
        "feedback_length": "85 nm",
    },
    "trap": {"field_amplitude": EXAMPLE["field_amplitude"], "ellipticity": EXAMPLE["ellipticity"]},
    "noise": {"shot_noise": True},
}
#: the paper's dumbbell in elliptical polarisation (its two librations at different omega)
DUMBBELL_CONFIG = {"trap": {"ellipticity": 0.3}, "noise": {"shot_noise": True}}


def _toml(data: dict) -> str:
    """These configs as TOML (tables of strings, numbers, booleans and lists of numbers)."""
    lines = []
    for section, table in data.items():
        lines.append(f"[{section}]")
        lines += [f"{k} = {json.dumps(v)}" for k, v in table.items()]
    return "\n".join(lines) + "\n"


def _tilted_alpha() -> np.ndarray:
    """The example's alpha with its axes tilted away from the principal axes of inertia: the
    modes are then not rotations about body axes, and V mixes them (as tests/test_rigid_kernel)."""
    from scipy.spatial.transform import Rotation

    Rt = Rotation.from_rotvec([0.25, -0.4, 0.3]).as_matrix()
    return Rt @ np.diag(EXAMPLE["polarizability"]) @ Rt.T


def _rotor(body: str) -> rg.RigidRotor:
    if body == "example":
        return rg.RigidRotor(**EXAMPLE)
    if body == "tilted":
        return rg.RigidRotor(**{**EXAMPLE, "polarizability": _tilted_alpha()})
    return parse_config(DUMBBELL_CONFIG)._rigid_system().rotor


def _at_rest(rotor: rg.RigidRotor, n: int) -> tuple[np.ndarray, np.ndarray]:
    q = np.tile(rg.quaternion_from_matrix(rg.equilibrium_rotations(rotor)[0]), (n, 1))
    return q, np.zeros((n, 3))


# --------------------------------------------------------------------------------------------
# closed forms and identities (rounding only)
# --------------------------------------------------------------------------------------------


@pytest.mark.parametrize("cfg", [EXAMPLE_CONFIG, DUMBBELL_CONFIG], ids=["example", "dumbbell"])
def test_backaction_summed_over_modes_is_the_shot_noise_heating_rate(cfg):
    """sum_k hbar omega_k Gamma_ba,k / k_B = RigidSystem.shot_noise_heating_rate (K/s), the
    body-frame route sum_i D_ii / I_i / k_B (Eq. M8: tr(V^T D V) = tr(D J^-1)), to 1e-12."""
    system = parse_config(cfg)._rigid_system()
    per_mode = modes.confined_modes(system)
    total = sum(m.backaction_rate * sc.hbar * m.frequency for m in per_mode) / sc.k
    assert system.shot_noise_heating_rate > 0
    assert math.isclose(total, system.shot_noise_heating_rate, rel_tol=1e-12)


def test_dumbbell_rates_and_zero_point_angles_are_the_symmetric_tops_closed_forms():
    """The dumbbell through the general-body conversion: confined modes y (eta, omega_eta) and
    z (xi, omega_xi), the x spin free; theta_zpf = sqrt(hbar/(2 I_perp omega)) (J_k = I_perp) and
    the backaction rates those of noise.shot_noise_phonon_rates (D/(I_perp hbar omega)), 1e-10."""
    cfg = parse_config(DUMBBELL_CONFIG)
    top = cfg.system()  # the symmetric engine's system of the same config
    found = {m.axis: m for m in modes.config_modes(cfg)}
    assert sorted(found) == ["y", "z"]
    d_xi, d_eta = sym_noise.shot_noise_phonon_rates(top.particle, top.trap)
    for axis, omega, rate in (("y", top.omega_eta, d_eta), ("z", top.omega_xi, d_xi)):
        m = found[axis]
        assert math.isclose(m.frequency, omega, rel_tol=1e-10)
        assert math.isclose(m.moment, top.inertia_perp, rel_tol=1e-12)
        zpf = math.sqrt(sc.hbar / (2.0 * top.inertia_perp * omega))
        assert math.isclose(m.theta_zpf, zpf, rel_tol=1e-10)
        assert math.isclose(m.backaction_rate, rate, rel_tol=1e-10)


def test_mode_moments_and_damping_by_a_second_formula():
    """Tilted body (modes mixed): J_k = u_k^T J u_k for the unit mode axis u_k (Eq. M2), and for
    an isotropic damping Gamma_i = g every mode decays at g (V^T J V = 1, Eq. M5), 1e-12;
    the thermal rate is Gamma_k k_B T / (hbar omega_k) (Eq. M6)."""
    rotor = _rotor("tilted")
    w, V = modes.mode_basis(rotor)
    J = rg.lab_inertia(rotor)
    u = V / np.linalg.norm(V, axis=0)
    assert np.allclose(modes.effective_moments(V), np.einsum("ik,ij,jk->k", u, J, u), rtol=1e-12)
    assert np.allclose(modes.mode_damping_rates(rotor, (7.0, 7.0, 7.0)), 7.0, rtol=1e-12)
    gamma = (1e3, 2e3, 3e3)
    g = modes.mode_damping_rates(rotor, gamma)
    th = modes.thermal_rates(rotor, gamma, 4.0)
    assert np.allclose(th, g * sc.k * 4.0 / (sc.hbar * w), rtol=1e-12)


# --------------------------------------------------------------------------------------------
# the fast engine's noise, per mode
# --------------------------------------------------------------------------------------------


@pytest.mark.parametrize("body", ["example", "tilted", "dumbbell"])
def test_shot_noise_heats_each_mode_at_its_backaction_rate(body):
    """Shot noise only, 1024 trajectories at rest at equilibrium for 0.2 ms: the mean mode
    energy (mode_energies) of mode k grows at hbar omega_k Gamma_ba,k (J/s), within 4 standard
    errors per mode (the displacements stay ~1e-6 rad: the linear theory is exact to far below
    the error bar), and the error bar is below 10 % of the rate (the test can tell)."""
    rotor = _rotor(body)
    N, t = 1024, 2e-4
    q0, pi0 = _at_rest(rotor, N)
    q, pi = integrate_rigid_fast(
        rotor,
        None,
        q0,
        pi0,
        np.array([0.0, t]),
        noise=RigidNoise(wavelength=LAMBDA),
        rng_state=noise_rng_states(23, range(N)),
    )
    E = rg.mode_energies(rotor, q[:, -1], pi[:, -1]) * sc.k  # (N, 3) J
    w, _ = modes.mode_basis(rotor)
    rates = modes.backaction_rates(rotor, LAMBDA)
    c = modes.confined(w)
    expected = rates[c] * sc.hbar * w[c] * t
    mean, se = E[:, c].mean(axis=0), E[:, c].std(axis=0, ddof=1) / math.sqrt(N)
    assert np.all(np.abs(mean - expected) < 4 * se), (mean / expected, se / expected)
    assert np.all(se < 0.1 * expected)
    if not np.all(c):  # a free axis (the dumbbell's spin) is not kicked at equilibrium
        D = rigid_shot_noise_diffusion(rotor, LAMBDA, frame="lab")
        assert np.all(np.abs(modes.mode_heating(rotor, D)[~c]) < 1e-12 * np.max(np.abs(D)))


def test_gas_relaxes_each_mode_at_its_damping_rate_to_equipartition():
    """Gas only on the tilted body, Gamma = (1, 2, 3)e3 /s about the body axes at T_gas = 2 K,
    from rest: each mode's mean occupation follows n_k + 1/2 = (k_B T/(hbar omega_k))
    (1 - exp(-Gamma_k t)) with Gamma_k = thermal_rate hbar omega_k / (k_B T) (Eq. M9), at
    t = 0.1, 0.4, 1.2, 3 ms (the slope at first, the relaxation, then equipartition per mode),
    within 4 standard errors; 1024 trajectories. Neglected: the off-diagonal damping between
    modes and the 2 omega terms, O(Gamma/|omega_j - omega_k|) ~ 3e-3, far below the error bar
    (3 %)."""
    rotor = _rotor("tilted")
    N, T = 1024, 2.0
    gamma = (1e3, 2e3, 3e3)
    times = np.linspace(0.0, 3e-3, 31)
    pick = [1, 4, 12, 30]  # t = 0.1, 0.4, 1.2, 3 ms
    q0, pi0 = _at_rest(rotor, N)
    q, pi = integrate_rigid_fast(
        rotor,
        None,
        q0,
        pi0,
        times,
        noise=RigidNoise(gas_damping=gamma, gas_temperature=T),
        rng_state=noise_rng_states(29, range(N)),
    )
    w, _ = modes.mode_basis(rotor)
    n_th = sc.k * T / (sc.hbar * w)
    G = modes.thermal_rates(rotor, gamma, T) / n_th  # Gamma_k (1/s)
    assert np.ptp(G) > 0.3 * np.min(G)  # the modes relax at distinct rates
    n = modes.occupation(rotor, q[:, pick], pi[:, pick])  # (N, 4, 3)
    expected = n_th * -np.expm1(-np.outer(times[pick], G)) - 0.5
    mean, se = n.mean(axis=0), n.std(axis=0, ddof=1) / math.sqrt(N)
    assert np.all(np.abs(mean - expected) < 4 * se), ((mean + 0.5) / (expected + 0.5), se)
    assert np.all(se < 0.05 * (expected + 0.5))


# --------------------------------------------------------------------------------------------
# occupation
# --------------------------------------------------------------------------------------------


def test_canonical_occupation_is_kT_over_hbar_omega_minus_a_half():
    """The dumbbell's canonical ensemble at 30 K (rg.thermal_states: Haar orientations weighted by
    exp(-U/k_B T)): <n_k> = k_B T/(hbar omega_k) - 1/2 within 4 standard errors for the two
    librations (2048 states; the anharmonic part is O(k_B T / depth) = 2e-4 relative, below the
    2 % error bar); the free spin's occupation is NaN."""
    rotor = _rotor("dumbbell")
    T, N = 30.0, 2048
    q, pi = rg.thermal_states(rotor, range(N), 7, T)
    n = modes.occupation(rotor, q, pi)
    w, _ = modes.mode_basis(rotor)
    assert np.all(np.isnan(n[:, 0])) and not modes.confined(w)[0]
    expected = sc.k * T / (sc.hbar * w[1:]) - 0.5
    mean, se = n[:, 1:].mean(axis=0), n[:, 1:].std(axis=0, ddof=1) / math.sqrt(N)
    assert np.all(np.abs(mean - expected) < 4 * se), (mean / expected, se / expected)
    assert np.all(se < 0.03 * expected)


def test_a_symmetric_top_asking_for_occupation_runs_on_the_general_engine():
    """The dumbbell with ``occupation`` (here only in the reductions) is routed to the general
    engine; the series is mode_energy / (hbar omega_k / k_B) - 1/2 (NaN for the free x spin),
    and its statistics and final values are those of the series (numpy, 1e-12 / bitwise)."""
    base = {
        "run": {"trajectories": 6, "duration": "20 us", "seed": 4},
        "environment": {"temperature": 1.0},
        "output": {"sample_interval": "2 us", "variables": ["mode_energy", "occupation"]},
    }
    reduced = {**base["output"], "variables": [], "statistics": ["occupation"]}
    assert parse_config({**base, "output": reduced}).engine == "general"
    cfg = {
        **base,
        "output": {**base["output"], "statistics": ["occupation"], "final": ["occupation"]},
    }
    assert parse_config(cfg).engine == "general"
    ds = nanorotor.simulate(cfg, progress=False, workers=1)
    occ, me = ds["occupation"], ds["mode_energy"].values
    assert occ.dims == ("trajectory", "time", "mode") and occ.attrs["units"] == "1"
    w = np.array(parse_config(cfg)._rigid_system().libration_frequencies)
    assert np.all(np.isnan(occ.values[..., 0]))
    quantum = sc.hbar * w[1:] / sc.k
    assert np.allclose(occ.values[..., 1:], me[..., 1:] / quantum - 0.5, rtol=1e-13, atol=0)
    assert ds["occupation_mean"].dims == ("time", "mode")
    mean = ds["occupation_mean"].values
    assert np.allclose(mean[:, 1:], occ.values[..., 1:].mean(axis=0), rtol=1e-12, atol=0)
    assert np.array_equal(ds["occupation_final"].values, occ.values[:, -1], equal_nan=True)


# --------------------------------------------------------------------------------------------
# nanorotor info
# --------------------------------------------------------------------------------------------


@pytest.mark.parametrize("cfg", [EXAMPLE_CONFIG, DUMBBELL_CONFIG], ids=["example", "dumbbell"])
def test_info_json_holds_the_modes(tmp_path, cfg):
    """``nanorotor info --json`` has a ``modes`` entry with, per confined mode, axis, frequency,
    theta_zpf, thermal_rate and backaction_rate: those of modes.config_modes (and the measured
    loop's measurement_rate, occupation_theory, occupation_minimum, null without a
    [measurement]); the text info a table of them."""
    path = tmp_path / "c.toml"
    path.write_text(_toml(cfg))
    res = CliRunner().invoke(app, ["info", "--json", str(path)])
    assert res.exit_code == 0, res.output
    entry = json.loads(res.output)["modes"]
    want = [m.as_info() for m in modes.config_modes(parse_config(cfg))]
    assert entry["value"] == want and entry["unit"] == modes.MODE_UNITS
    assert [set(m) for m in entry["value"]] == [
        {"axis", "frequency", "theta_zpf", "thermal_rate", "backaction_rate"}
        | set(modes.MEASURED_COLUMNS)
    ] * len(want)
    # no [measurement]: the measured loop's fields are null (tests/test_info_loop.py)
    assert all(m[k] is None for m in entry["value"] for k in modes.MEASURED_COLUMNS)
    assert len(want) == (3 if cfg is EXAMPLE_CONFIG else 2)
    text = CliRunner().invoke(app, ["info", str(path)])
    assert text.exit_code == 0 and "confined libration modes" in text.output
