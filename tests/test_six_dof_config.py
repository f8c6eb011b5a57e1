"""``trap.beam = "gaussian"`` in a config: the centre of mass runs with the rotation (issue 25).

Second routes: equipartition of the thermal centre-of-mass states (3 k_B T in com_energy, k_B
T/2 per velocity component, with stated SE), the equilibrium of nanorotor.focus as their mean
position; the same seed gives the same trajectories in any chunk; bad input refused naming the
key (exit 2).
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from typer.testing import CliRunner

from nanorotor import constants as sc
from nanorotor import focus
from nanorotor.cli import app
from nanorotor.config import parse_config
from nanorotor.ensemble import trajectory_observables

GAUSSIAN = {
    "trap": {"beam": "gaussian"},
    "run": {"trajectories": 400, "duration": 2e-5},
    "output": {"sample_interval": 1e-5, "variables": ["position", "velocity", "com_energy"]},
}


#: a general body in the focus: the asymmetric example body's tensors, elliptical light
ASYMMETRIC = {
    "particle": {
        "shape": "rigid",
        "mass": "2.06e-17 kg",
        "moments_of_inertia": [1.0e-31, 0.8e-31, 0.3e-31],
        "polarizability": [3.0e-32, 3.3e-32, 4.3e-32],
        "feedback_length": "85 nm",
    },
    "trap": {"beam": "gaussian", "field_amplitude": 1.4e7, "ellipticity": 0.39},
}


@pytest.mark.parametrize("body", ["dumbbell", "asymmetric"])
def test_thermal_centre_of_mass_is_canonical(body):
    """400 thermal states at 300 K: mean com_energy = 3 T (kinetic 3/2 + harmonic potential 3/2,
    both in K) within 3 SE at t = 0 and after 20 us (the run keeps it: the small-oscillation
    energy is nearly conserved), m <v_i^2> = k_B T per axis within 3 SE, and the mean position
    is the focus theory's equilibrium (z_d on the axis) within 3 SE; on the paper's dumbbell
    (a symmetric top, on the general engine) and on an asymmetric body in elliptical light."""
    cfg = parse_config(GAUSSIAN if body == "dumbbell" else {**GAUSSIAN, **ASYMMETRIC})
    out = trajectory_observables(cfg, np.arange(cfg.run.trajectories), workers=2)
    n = cfg.run.trajectories
    e = out["com_energy"]
    for i in (0, -1):
        se = e[:, i].std(ddof=1) / math.sqrt(n)
        assert abs(e[:, i].mean() - 900.0) < 3 * se, (i, e[:, i].mean(), se)
    system = cfg.system()
    m = system.focus.mass
    kin = m * out["velocity"][:, 0] ** 2 / sc.k  # (N, 3), K
    se = kin.std(axis=0, ddof=1) / math.sqrt(n)
    assert np.all(np.abs(kin.mean(axis=0) - 300.0) < 3 * se), (kin.mean(axis=0), se)
    r_eq = np.array(system.focus.equilibrium)
    pos = out["position"][:, 0]
    se = pos.std(axis=0, ddof=1) / math.sqrt(n)
    assert np.all(np.abs(pos.mean(axis=0) - r_eq) < 3 * se), (pos.mean(axis=0), r_eq, se)
    if body == "dumbbell":  # the paper's Appendix B range
        assert 0.14 < r_eq[2] / focus.rayleigh_range(system.trap) < 0.16


def test_centre_of_mass_does_not_depend_on_chunks():
    """Trajectories 5..8 alone give the same position, velocity and orientation, bitwise, as in
    the whole ensemble (per-trajectory streams for the rotation's and the COM's states)."""
    data = {**GAUSSIAN, "run": {"trajectories": 12, "duration": 2e-5}}
    data["output"] = {**GAUSSIAN["output"], "variables": ["position", "velocity", "quaternion"]}
    cfg = parse_config(data)
    whole = trajectory_observables(cfg, np.arange(12), workers=2)
    part = trajectory_observables(cfg, np.arange(5, 9), workers=1)
    for name in ("position", "velocity", "quaternion"):
        assert np.array_equal(whole[name][5:9], part[name]), name


def test_plane_beam_rotation_is_unchanged_by_the_gaussian_key_default():
    """The default (trap.beam = "plane") keeps the centre of mass fixed and has no COM output."""
    cfg = parse_config({})
    assert cfg.trap.beam == "plane" and cfg._rigid_system().focus is None


BAD = {
    "gaussian-with-gas": (
        {"trap": {"beam": "gaussian"}, "environment": {"pressure": 1e-3}},
        ["trap.beam", "gaussian", "environment.pressure"],
    ),
    "gaussian-with-angular-frequency": (
        {"trap": {"beam": "gaussian", "angular_frequency": 2e6}},
        ["trap.beam", "angular_frequency", "power"],
    ),
    "position-without-gaussian": (
        {"output": {"variables": ["position"]}},
        ["output.variables", "position", "trap.beam"],
    ),
    "gravity-without-gaussian": (
        {"trap": {"gravity": [0, 0, -9.81]}},
        ["trap.gravity", "gaussian"],
    ),
    "focus-cannot-trap": (
        {"trap": {"beam": "gaussian", "numerical_aperture": 0.1}},
        ["trap.beam", "scattering", "gradient"],
    ),
    "symmetric-engine-forced": (
        {"trap": {"beam": "gaussian"}, "run": {"engine": "symmetric"}},
        ["trap.beam", "general"],
    ),
}


def _toml(data: dict) -> str:
    lines = []
    for section, table in data.items():
        lines.append(f"[{section}]")
        lines += [f"{k} = {json.dumps(v)}" for k, v in table.items()]
    return "\n".join(lines) + "\n"


@pytest.mark.parametrize("name", sorted(BAD))
def test_bad_gaussian_input_is_refused_naming_the_key(tmp_path, name):
    data, words = BAD[name]
    path = tmp_path / "c.toml"
    path.write_text(_toml(data))
    res = CliRunner().invoke(app, ["info", str(path)])
    text = " ".join(res.output.split())
    assert res.exit_code == 2, (res.exit_code, text)
    assert "Traceback" not in text and text.count("error:") == 1, text
    for w in words:
        assert w in text, (w, text)


def test_position_spectrum_peaks_at_the_centre_of_mass_frequencies():
    """The ensemble PSD of the position (64 thermal trajectories, 1 ms, 0.2 ms Welch segments:
    5 kHz bins) peaks at the focus theory's Omega_x/2pi, Omega_y/2pi, Omega_z/2pi (125.5, 125.5,
    39.0 kHz for the paper's dumbbell) within one bin."""
    import nanorotor

    data = {
        "trap": {"beam": "gaussian"},
        "run": {"trajectories": 64, "duration": 1e-3},
        "output": {
            "sample_interval": 1e-6,
            "variables": ["com_energy"],
            "psd": ["position"],
            "psd_window": 2e-4,
        },
    }
    ds = nanorotor.simulate(data)
    system = parse_config(data).system()
    omega = focus.com_frequencies(system)
    f = ds.frequency.values
    for k, axis in enumerate("xyz"):
        peak = f[int(np.argmax(ds.position_psd.sel(axis=axis).values[1:])) + 1]
        assert abs(peak - omega[k] / (2 * math.pi)) <= (f[1] - f[0]), (axis, peak, omega[k])
