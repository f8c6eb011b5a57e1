"""General bodies through the config, `nanorotor info --json`, the run and the sweeps: each
number against an independent route (the paper's values, a closed form written out here, or the
other engine)."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from typer.testing import CliRunner

from nanorotor.cli import app
from nanorotor.config import ConfigError, parse_config

RUNNER = CliRunner()

DUMBBELL_CLUSTER = {
    "shape": "cluster",
    "spheres": [
        {"center": ["-85 nm", "0 nm", "0 nm"], "radius": "85 nm"},
        {"center": ["85 nm", "0 nm", "0 nm"], "radius": "85 nm"},
    ],
}
DIMER = {
    "shape": "cluster",
    "spheres": [
        {"center": ["-85 nm", "0 nm", "0 nm"], "radius": "85 nm"},
        {"center": ["60 nm", "0 nm", "0 nm"], "radius": "60 nm"},
    ],
}
TABLE_BODY = {
    "shape": "rigid",
    "mass": "2.06e-17 kg",
    "moments_of_inertia": [1.0e-31, 0.8e-31, 0.3e-31],
    "polarizability": [3.0e-32, 3.3e-32, 4.3e-32],
    "feedback_length": "85 nm",
}


def _toml(data: dict) -> str:
    """A small TOML writer for these configs (tables of scalars, lists, inline tables)."""

    def value(v):
        if isinstance(v, str):
            return json.dumps(v)
        if isinstance(v, bool):
            return "true" if v else "false"
        if isinstance(v, dict):
            return "{ " + ", ".join(f"{k} = {value(x)}" for k, x in v.items()) + " }"
        if isinstance(v, list):
            return "[" + ", ".join(value(x) for x in v) + "]"
        return repr(v)

    lines = []
    for section, table in data.items():
        lines.append(f"[{section}]")
        lines.extend(f"{k} = {value(v)}" for k, v in table.items())
    return "\n".join(lines) + "\n"


def _info(tmp_path, data: dict) -> dict:
    path = tmp_path / "c.toml"
    path.write_text(_toml(data))
    res = RUNNER.invoke(app, ["info", str(path), "--json"])
    assert res.exit_code == 0, res.output
    return {k: v["value"] for k, v in json.loads(res.output).items()}


def test_two_touching_spheres_are_the_papers_dumbbell(tmp_path):
    # paper Sec. II: M = 1.029e-17 kg, I_x = 1.041e-31, I_z = 2.974e-32 kg m^2 (R = 85 nm,
    # 2000 kg/m^3); the cluster's inertia is computed by the parallel-axis theorem
    q = _info(tmp_path, {"particle": DUMBBELL_CLUSTER})
    assert q["mass"] == pytest.approx(1.029e-17, rel=5e-4)
    ix, iy, iz = q["moments_of_inertia"]
    assert ix == pytest.approx(1.041e-31, rel=5e-4) and iy == pytest.approx(ix, rel=1e-12)
    assert iz == pytest.approx(2.974e-32, rel=5e-4)
    # the same particle as shape = "dumbbell" (default cluster polarizability): same tensors,
    # and its libration frequencies [0 (spin about x), omega_eta, omega_xi] in linear light
    d = _info(tmp_path, {"particle": {"shape": "dumbbell"}})
    assert d["moments_of_inertia"] == pytest.approx(q["moments_of_inertia"], rel=1e-12)
    a_c = np.sort(np.diag(q["polarizability"]))
    assert np.sort(np.diag(d["polarizability"])) == pytest.approx(a_c, rel=1e-9)
    w = d["libration_frequencies"]
    assert w[0] == 0.0 and w[1] == pytest.approx(w[2], rel=1e-12)
    assert q["libration_frequencies"][0] == pytest.approx(0.0, abs=1e-6 * w[1])
    assert q["libration_frequencies"][1:] == pytest.approx(
        _info(tmp_path, {"particle": {"shape": "dumbbell"}, "trap": {}})["libration_frequencies"][
            1:
        ],
        rel=1e-9,
    )


def test_dumbbell_info_gives_omega_for_both_models_beside_the_paper(tmp_path):
    q = _info(tmp_path, {"particle": {"shape": "dumbbell"}, "trap": {"power": "500 mW"}})
    cluster = next(v for k, v in q.items() if k.startswith("omega from laser, cluster"))
    spheroid = next(v for k, v in q.items() if k.startswith("omega from laser, spheroid"))
    assert q["omega of the paper (Sec. IV)"] == 2.19e6
    # docs/physics.md: 2.00e6 (two spheres, coupled multipoles) and 2.75e6 (spheroid)
    assert cluster == pytest.approx(2.00e6, rel=3e-3)
    assert spheroid == pytest.approx(2.75e6, rel=3e-3)
    assert q["omega"] == pytest.approx(cluster, rel=1e-12)  # the default model is used


def _closed_form(E0, alphas, moments, theta):
    """Issue #13's small-angle frequencies for a diagonal alpha in the principal frame of
    inertia: omega_x^2 = E0^2 (a2 - a3) sin^2 th / (2 I'_1), omega_y^2 = E0^2 (a1 - a3)
    cos^2 th / (2 I'_2), omega_z^2 = E0^2 (a1 - a2) cos 2th / (2 I'_3), with I'_k the moment
    about the axis of the k-th largest polarizability (it lies along lab x, y, z)."""
    order = np.argsort(alphas)[::-1]
    a1, a2, a3 = np.asarray(alphas)[order]
    i1, i2, i3 = np.asarray(moments)[order]
    wx = math.sqrt(E0**2 * (a2 - a3) * math.sin(theta) ** 2 / (2 * i1))
    wy = math.sqrt(E0**2 * (a1 - a3) * math.cos(theta) ** 2 / (2 * i2))
    wz = math.sqrt(E0**2 * (a1 - a2) * math.cos(2 * theta) / (2 * i3))
    return [wx, wy, wz]


def test_rigid_body_frequencies_are_the_closed_form(tmp_path):
    data = {"particle": TABLE_BODY, "trap": {"field_amplitude": "1.4e7 V/m", "ellipticity": 0.39}}
    q = _info(tmp_path, data)
    assert q["mass"] == 2.06e-17
    assert q["moments_of_inertia"] == [1.0e-31, 0.8e-31, 0.3e-31]
    assert np.allclose(q["polarizability"], np.diag([3.0e-32, 3.3e-32, 4.3e-32]), rtol=0)
    expect = _closed_form(1.4e7, [3.0e-32, 3.3e-32, 4.3e-32], [1.0e-31, 0.8e-31, 0.3e-31], 0.39)
    assert q["libration_frequencies"] == pytest.approx(expect, rel=1e-10)


@pytest.mark.parametrize(
    "particle",
    [
        {"shape": "spheroid", "semi_axis_long": "170 nm", "semi_axis_short": "85 nm"},
        {"shape": "ellipsoid", "semi_axes": ["150 nm", "90 nm", "60 nm"]},
        DIMER,
    ],
    ids=["spheroid", "ellipsoid", "dimer"],
)
def test_every_shape_reports_its_tensors_and_frequencies(tmp_path, particle):
    q = _info(tmp_path, {"particle": particle, "trap": {"ellipticity": 0.3}})
    for key in ("mass", "moments_of_inertia", "polarizability", "libration_frequencies"):
        assert key in q, key
    alpha = np.array(q["polarizability"])
    assert alpha.shape == (3, 3) and np.allclose(alpha, alpha.T, rtol=0, atol=1e-45)
    w = np.array(q["libration_frequencies"])
    assert w.shape == (3,) and np.all(w >= 0) and np.all(np.isfinite(w))
    if particle["shape"] in ("ellipsoid", "cluster"):
        # alpha is diagonal in the principal frame of these bodies: the closed form holds
        from nanorotor.trap import Trap

        E0 = Trap().field_amplitude
        expect = _closed_form(E0, np.diag(alpha), q["moments_of_inertia"], 0.3)
        assert w == pytest.approx(expect, rel=1e-6)
        if particle["shape"] == "ellipsoid":  # three distinct axes: three confined librations
            assert np.all(w > 0)
        else:  # two collinear spheres are a symmetric top about their axis: a free spin
            assert w[0] == pytest.approx(0.0, abs=1e-6 * w[1]) and np.all(w[1:] > 0)


def test_ellipsoid_inertia_is_exact(tmp_path):
    # I about body axis k = m (b^2 + c^2)/5 for semi-axes along the other two
    q = _info(tmp_path, {"particle": {"shape": "ellipsoid", "semi_axes": [150e-9, 90e-9, 60e-9]}})
    a, b, c = 150e-9, 90e-9, 60e-9
    m = 2000.0 * 4 / 3 * math.pi * a * b * c
    assert q["mass"] == pytest.approx(m, rel=1e-12)
    expect = sorted([m * (b * b + c * c) / 5, m * (a * a + c * c) / 5, m * (a * a + b * b) / 5])
    assert sorted(q["moments_of_inertia"]) == pytest.approx(expect, rel=1e-12)


BAD = [
    (
        {
            "particle": {
                "shape": "cluster",
                "spheres": [
                    {"center": ["-80 nm", 0, 0], "radius": "85 nm"},
                    {"center": ["85 nm", 0, 0], "radius": "85 nm"},
                ],
            }
        },
        ["spheres[0] and spheres[1] overlap"],
    ),
    (
        {
            "particle": {
                "shape": "cluster",
                "spheres": [
                    {"center": ["-85 nm", 0, 0], "radius": "85 nm"},
                    {"center": ["300 nm", 0, 0], "radius": "85 nm"},
                ],
            }
        },
        ["do not touch", "spheres"],
    ),
    ({"particle": {"shape": "cluster", "spheres": []}}, ["particle.spheres", "at least 1"]),
    (
        {"particle": {"shape": "cluster", "spheres": [{"center": [0, 0, 0], "radius": "-5 nm"}]}},
        ["particle.spheres.0.radius", "-5 nm"],
    ),
    (
        {"particle": {"shape": "ellipsoid", "semi_axes": ["150 nm", "0 nm", "60 nm"]}},
        ["particle.semi_axes.1", "0 nm"],
    ),
    ({"particle": {"shape": "ellipsoid"}}, ["needs semi_axes"]),
    (
        {"particle": {**TABLE_BODY, "moments_of_inertia": [1e-31, -1e-32, 3e-32]}},
        ["particle.moments_of_inertia.1", "-1e-32"],
    ),
    (
        {"particle": {**TABLE_BODY, "moments_of_inertia": [1e-31, 3e-32, 3e-32]}},
        ["triangle inequality", "I_y + I_z >= I_x"],
    ),
    (
        {"particle": {**TABLE_BODY, "polarizability": [[3, 1, 0], [0, 3, 0], [0, 0, 4]]}},
        ["polarizability must be a symmetric", "[[3.0, 1.0, 0.0]"],
    ),
    ({"particle": TABLE_BODY, "trap": {"ellipticity": 0.8}}, ["trap.ellipticity", "0.8"]),
    ({"particle": TABLE_BODY, "initial": {"quaternion": [0, 0, 0, 0]}}, ["quaternion", "nonzero"]),
    (
        {"particle": TABLE_BODY, "trap": {"angular_frequency": 2e6}},
        ["angular_frequency", "symmetric top"],
    ),
    (
        {
            "particle": {"shape": "dumbbell"},
            "run": {"engine": "symmetric"},
            "feedback": {"signal": "zeta"},
        },
        ["zeta", "spin angle"],
    ),
    (
        {
            "particle": {"shape": "ellipsoid", "semi_axes": ["150 nm", "90 nm", "60 nm"]},
            "run": {"engine": "symmetric"},
        },
        ["run.engine = 'symmetric'", "not a symmetric top"],
    ),
    (
        {
            "particle": {"shape": "dumbbell"},
            "trap": {"angular_frequency": 2e6},
            "noise": {"shot_noise": True},
            "output": {"variables": ["quaternion"]},
        },
        ["trap.angular_frequency with noise.shot_noise", "quaternion", "no engine has both"],
    ),
    (
        {
            "particle": {"shape": "dumbbell"},
            "run": {"engine": "symmetric"},
            "output": {"variables": ["quaternion"]},
        },
        ["run.engine = 'symmetric'", "quaternion", "spin angle"],
    ),
    (
        {"particle": {**TABLE_BODY, "density": 2000}},
        ["density and refractive_index do not apply"],
    ),
    ({"particle": {"shape": "rigid", "mass": 1e-17}}, ["needs moments_of_inertia"]),
    (
        {
            "particle": {"shape": "dumbbell"},
            "run": {"engine": "symmetric"},
            "initial": {"quaternion": [1, 0, 0, 0]},
        },
        ["initial.quaternion", "singular"],
    ),
    (
        {"particle": {**TABLE_BODY, "polarizability": [[3, 0, 0], [0, 3], [0, 0, 4]]}},
        ["polarizability must be 3 finite numbers or a finite 3x3 table"],
    ),
    (
        {
            "particle": {"shape": "ellipsoid", "semi_axes": ["150 nm", "90 nm", "60 nm"]},
            "environment": {"pressure": "760 Torr"},
        },
        ["environment.pressure = 101325 Pa", "free-molecular", "rotational_damping"],
    ),
    (
        {"particle": {"shape": "ellipsoid", "semi_axes": ["90 nm", "90 nm", "90 nm"]}},
        ["isotropic polarizability", "no torque"],
    ),
    (
        {"particle": {"shape": "cluster", "spheres": [{"center": [0, 0, 0], "radius": "90 nm"}]}},
        ["isotropic polarizability"],
    ),
    (
        {"particle": {**TABLE_BODY, "polarizability": [3e-32, 3e-32, 3e-32]}},
        ["isotropic polarizability"],
    ),
    (
        {"particle": TABLE_BODY, "environment": {"pressure": "1e-3 Torr"}},
        ["no gas model", "environment.rotational_damping"],
    ),
]


@pytest.mark.parametrize("data, words", BAD)
def test_bad_general_body_exits_2_naming_key_and_value(tmp_path, data, words):
    with pytest.raises(ConfigError) as exc:
        parse_config(data, "bad.toml")
    for w in words:
        assert w in str(exc.value), (w, str(exc.value))
    path = tmp_path / "bad.toml"
    path.write_text(_toml(data))
    res = RUNNER.invoke(app, ["info", str(path)])
    assert res.exit_code == 2, res.output
    assert "Traceback" not in res.output


def test_quaternion_initial_state_of_the_symmetric_top():
    # second route: n = R e_z and L = R (I Omega) from the quaternion directly
    from nanorotor.ensemble import initial_states
    from nanorotor.models.rigid import rotation_matrix

    q = [0.9, 0.2, -0.3, 0.25]
    w = [3e5, -2e5, 4e5]
    cfg = parse_config({"initial": {"quaternion": q, "body_angular_velocity": w}})
    s = cfg.system()
    n, L = initial_states(cfg, s, [0, 1]).to_vector(s)
    R = rotation_matrix(np.array(q) / np.linalg.norm(q))
    inertia = np.array([s.inertia_perp, s.inertia_perp, s.inertia_axial])
    assert n[1] == pytest.approx(R[:, 2], abs=1e-14)
    assert L[0] == pytest.approx(R @ (inertia * w), rel=1e-12)


def test_geometry_sweeps_resolve_paths_into_lists():
    from nanorotor.sweeps import SweepError, plan_sweep

    base = {"particle": DIMER, "run": {"trajectories": 2}}
    plan = plan_sweep(
        base,
        {
            "mode": "zip",
            "particle.spheres[1].radius": ["60 nm", "70 nm"],
            "particle.spheres[1].center[0]": ["60 nm", "70 nm"],
        },
    )
    (r, c) = plan.parameters
    assert r.values == pytest.approx((60e-9, 70e-9)) and r.units == "m"
    assert c.values == pytest.approx((60e-9, 70e-9)) and c.units == "m"
    assert plan.points[1].particle.spheres[1].radius == pytest.approx(70e-9)
    assert plan.points[1].particle.spheres[1].center[0] == pytest.approx(70e-9)
    plan = plan_sweep(
        {"particle": {"shape": "ellipsoid", "semi_axes": ["150 nm", "90 nm", "60 nm"]}},
        {"particle.semi_axes[0]": {"start": "120 nm", "stop": "180 nm", "num": 3}},
    )
    assert plan.parameters[0].values == pytest.approx((120e-9, 150e-9, 180e-9))
    assert [p.particle.semi_axes[0] for p in plan.points] == pytest.approx([120e-9, 150e-9, 180e-9])
    # a point that would make overlapping spheres is refused, naming it
    with pytest.raises(SweepError, match="overlap"):
        plan_sweep(base, {"particle.spheres[1].radius": ["70 nm"]})
    with pytest.raises(SweepError, match="no item 5"):
        plan_sweep(base, {"particle.spheres[5].radius": ["70 nm"]})


def test_rigid_run_writes_quaternions_and_mode_energies(tmp_path):
    # the reference route (DOP853) on the table body: |q| = 1, the mode energies add up to eps
    # (to the anharmonic part, O(k_B T / depth) ~ 1e-3 at 30 K), and feedback on all three
    # axes lowers every mode's energy
    import xarray as xr

    from nanorotor import run_ensemble

    cfg = parse_config(
        {
            "particle": TABLE_BODY,
            "trap": {"field_amplitude": "1.4e7 V/m", "ellipticity": 0.39},
            "feedback": {"signal": "xi+eta+zeta", "strength": "1e9 s/m^2"},
            "environment": {"temperature": 30.0},
            "run": {"trajectories": 3, "duration": "20 us", "method": "reference"},
            "output": {
                "sample_interval": "2 us",
                "variables": ["energy", "quaternion", "mode_energy"],
            },
        }
    )
    out = run_ensemble(cfg, tmp_path / "r.nc")
    with xr.open_dataset(out) as d:
        assert list(d.component.values) == ["w", "x", "y", "z"]
        qn = np.linalg.norm(d.quaternion.values, axis=-1)
        assert np.allclose(qn, 1.0, atol=1e-12)
        total = d.mode_energy.sum("mode").values
        assert np.allclose(total, d.energy.values, rtol=5e-3)
        assert d.energy.values[:, -1].sum() < 0.8 * d.energy.values[:, 0].sum()


def _cfg(particle, **sections):
    data = {"particle": particle, **sections}
    return parse_config(data, "(test)")


def test_dimer_frequencies_from_info_are_the_psd_peaks(tmp_path):
    # issue #14: an 85 + 60 nm dimer in elliptical light; its libration frequencies from
    # `info --json` against the peaks of the PSD of xi = n_y (about lab z) and eta = n_z (about
    # lab y) of a cold (1 K) simulated ensemble, to 0.5 %. (A collinear dimer is a symmetric
    # top about its axis: its lab-x libration is a free spin, omega_x = 0.)
    from nanorotor import run_ensemble
    from nanorotor.reproduce.asymmetric import _peak, signal_psd, signal_series

    data = {"particle": DIMER, "trap": {"ellipticity": 0.3}}
    w = _info(tmp_path, data)["libration_frequencies"]
    cfg = parse_config(
        {
            **data,
            "environment": {"temperature": 1.0},
            "run": {"trajectories": 4, "duration": "2 ms", "seed": 5},
            "output": {"sample_interval": "0.25 us", "variables": ["quaternion"]},
        }
    )
    import xarray as xr

    with xr.open_dataset(run_ensemble(cfg, tmp_path / "d.nc")) as ds:
        sig = signal_series(ds, cfg)
    for name, expect in (("eta", w[1]), ("xi", w[2])):
        f, p = signal_psd(sig[name], 0.25e-6)
        got = 2 * math.pi * _peak(f, p, expect / (2 * math.pi))
        assert got == pytest.approx(expect, rel=5e-3), name


def test_cluster_dumbbell_runs_as_the_symmetric_top():
    # issue #13: a general body with two equal moments gives the trajectories of the dumbbell it
    # describes. The same initial state (quaternion + body rates) through both engines (the
    # general-body kernel, the symmetric-top kernel), feedback on xi+eta in elliptical light:
    # the energies agree to 1e-6 relative over 0.5 ms.
    from nanorotor.ensemble import trajectory_observables

    common = {
        "trap": {"ellipticity": 0.2},
        "feedback": {"signal": "xi+eta", "strength": "1e9 s/m^2"},
        "initial": {
            "quaternion": [0.70, 0.05, 0.69, 0.08],
            "body_angular_velocity": [2.0e5, -1.5e5, 3.0e5],
        },
        "run": {"trajectories": 1, "duration": "0.5 ms"},
        "output": {"sample_interval": "5 us", "variables": ["energy", "p_y", "p_z"]},
    }
    top = trajectory_observables(_cfg({"shape": "dumbbell"}, **common), np.arange(1))
    body = trajectory_observables(_cfg(DUMBBELL_CLUSTER, **common), np.arange(1))
    assert top["energy"][0, 0] > 10.0  # a state far from equilibrium, and cooled
    assert top["energy"][0, -1] < 0.9 * top["energy"][0, 0]
    assert np.max(np.abs(body["energy"] / top["energy"] - 1)) < 1e-6
    for key in ("p_y", "p_z"):
        assert np.max(np.abs(body[key] - top[key])) < 1e-6


def test_zeta_cools_the_lab_x_libration_and_xi_eta_do_not():
    # reproduce asymmetric's claim on a reduced ensemble: with xi+eta+zeta every mode cools;
    # with xi+eta the libration about lab x keeps its thermal energy. Bands: the three-signal
    # run cools E_x 100-fold in 2 ms (a thermal mean of 16 has a relative SE ~ 1/4, so a
    # 20-fold margin is far outside chance); without zeta E_x stays within a factor 2.
    from nanorotor.ensemble import trajectory_observables
    from nanorotor.reproduce.asymmetric import asymmetric_config

    means = {}
    for signal in ("xi+eta+zeta", "xi+eta"):
        cfg = asymmetric_config(
            run={"trajectories": 16, "duration": "2 ms", "seed": 2},
            feedback={"signal": signal, "strength": "3e9 s/m^2"},
            output={"sample_interval": "0.5 ms", "variables": ["mode_energy"]},
        )
        me = trajectory_observables(cfg, np.arange(16))["mode_energy"]
        means[signal] = me.mean(axis=0)  # (time, mode)
    start = means["xi+eta"][0]
    assert np.allclose(means["xi+eta+zeta"][0], start)  # the same initial states
    assert np.all(start > 100.0)  # ~ k_B T = 300 K per mode
    assert np.all(means["xi+eta+zeta"][-1] < 0.01 * start)
    assert np.all(means["xi+eta"][-1][1:] < 0.01 * start[1:])
    assert 0.5 * start[0] < means["xi+eta"][-1][0] < 2.0 * start[0]


def test_run_kinetic_selects_the_free_rotation_of_the_general_engine():
    # run.kinetic = "exact" passes kinetic=EXACT to the general-body engine; "split" is the
    # default (unset, and out of the resolved config); a symmetric top's free rotation is
    # exact already (on either engine: two equal moments leave no remainder to split), so both
    # values change nothing on it; another value is refused
    from nanorotor.ensemble import trajectory_observables
    from nanorotor.integrators.fast_rigid import EXACT, integrate_rigid_fast

    def cfg(particle, kinetic=None, **extra):
        run = {"trajectories": 2, "duration": "20 us", "seed": 3}
        if kinetic is not None:
            run["kinetic"] = kinetic
        data = {"particle": particle, "run": run, **extra}
        general = particle["shape"] not in ("dumbbell", "spheroid")
        names = ["quaternion", "energy"] if general else ["energy"]
        data["output"] = {"sample_interval": "2 us", "variables": names}
        return parse_config(data, "(test)")

    trap = {"trap": {"field_amplitude": "1.4e7 V/m", "ellipticity": 0.39}}
    unset, split, exact = (cfg(TABLE_BODY, k, **trap) for k in (None, "split", "exact"))
    assert "kinetic" not in unset.to_toml_dict()["run"]
    assert exact.to_toml_dict()["run"]["kinetic"] == "exact"
    idx = np.arange(2)
    a = trajectory_observables(unset, idx)["quaternion"]
    b = trajectory_observables(split, idx)["quaternion"]
    c = trajectory_observables(exact, idx)["quaternion"]
    assert np.array_equal(a, b)
    assert not np.array_equal(a, c) and np.max(np.abs(a - c)) < 1e-6
    from nanorotor.ensemble import initial_states, rigid_max_rate

    s = exact.system()
    q0, pi0 = initial_states(exact, s, idx)
    q, _ = integrate_rigid_fast(
        s.rotor,
        s.feedback,
        q0,
        pi0,
        exact.sample_times(),
        temperature=s.temperature,
        kinetic=EXACT,
        max_rate=rigid_max_rate(exact, s),
    )
    assert np.array_equal(q, c)
    # the symmetric top
    top_unset = trajectory_observables(cfg({"shape": "dumbbell"}), idx)["energy"]
    top_exact = trajectory_observables(cfg({"shape": "dumbbell"}, "exact"), idx)["energy"]
    assert np.array_equal(top_unset, top_exact)
    top_split = trajectory_observables(cfg({"shape": "dumbbell"}, "split"), idx)["energy"]
    assert np.array_equal(top_unset, top_split)  # both name the exact free symmetric top
    with pytest.raises(ConfigError, match="run.kinetic"):
        cfg(TABLE_BODY, "jacobi", **trap)
