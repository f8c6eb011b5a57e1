"""``nanorotor info`` of the centre of mass in the focus (issue 25, item 4; docs/modes.md,
"The centre of mass in the focus"): ``com_frequencies`` (rad/s) and ``equilibrium_offset`` (m)
equal to nanorotor.focus on the config's own particle and the laser's own trap (never the
symmetric top's trap rescaled to trap.angular_frequency), checked by a second route -- the
on-axis closed forms of the gradient and scattering forces and their derivatives, written out
here from Eqs. (F1)-(F8) of nanorotor.focus -- and the Appendix B range of z_d/z_R; a focus that
cannot hold the body gives nulls and a ``com_note`` saying why, exit 0."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from typer.testing import CliRunner

from nanorotor import constants as sc
from nanorotor import focus as fc
from nanorotor.cli import app
from nanorotor.config import load_config, parse_config
from nanorotor.describe import COM_THEORY_NOTE
from nanorotor.detection import rayleigh_range

#: the asymmetric example body of tests/test_info_loop.py (a ``rigid`` body given by tensors)
ASYMMETRIC = {
    "particle": {
        "shape": "rigid",
        "mass": "2.06e-17 kg",
        "moments_of_inertia": [1.0e-31, 0.8e-31, 0.3e-31],
        "polarizability": [3.0e-32, 3.3e-32, 4.3e-32],
        "feedback_length": "85 nm",
    },
    "trap": {"field_amplitude": 1.4e7, "ellipticity": 0.39},
}
R = 60e-9
#: a bent three-sphere cluster (an asymmetric body whose polarizability is solved)
CLUSTER = {
    "particle": {
        "shape": "cluster",
        "spheres": [
            {"center": [0.0, 0.0, 0.0], "radius": R},
            {"center": [2 * R, 0.0, 0.0], "radius": R},
            {"center": [R, R * math.sqrt(3.0), 0.0], "radius": R},
        ],
        "feedback_length": "85 nm",
    },
}


def _value(v) -> str:
    """A TOML value: JSON's, with dicts as inline tables."""
    if isinstance(v, dict):
        return "{" + ", ".join(f"{k} = {_value(x)}" for k, x in v.items()) + "}"
    if isinstance(v, list):
        return "[" + ", ".join(_value(x) for x in v) + "]"
    return json.dumps(v)


def _toml(data: dict) -> str:
    lines = []
    for section, table in data.items():
        lines.append(f"[{section}]")
        lines += [f"{k} = {_value(v)}" for k, v in table.items()]
    return "\n".join(lines) + "\n"


def _info(tmp_path, data: dict | None, *flags: str):
    args = ["info", *flags]
    if data is not None:
        path = tmp_path / "c.toml"
        path.write_text(_toml(data))
        args.append(str(path))
    return CliRunner().invoke(app, args, env={"COLUMNS": "240"})


def _info_json(tmp_path, data: dict | None) -> dict:
    res = _info(tmp_path, data, "--json")
    assert res.exit_code == 0, res.output
    return json.loads(res.output)


def _with_ellipticity(data: dict, ellipticity: float) -> dict:
    out = {k: dict(v) for k, v in data.items()}
    out["trap"]["ellipticity"] = ellipticity
    return out


def _closed_forms(body: fc.FocusBody, trap) -> tuple[np.ndarray, float]:
    """(Omega_x, Omega_y, Omega_z) (rad/s) and z_d (m), the second route: the body's principal
    polarizabilities alpha_1 >= alpha_2 along lab x, y at R0 (F7), a = e^dagger alpha_lab e,
    s = e^dagger alpha_lab^2 e, b = k^3 s/(6 pi eps0); u_d solves u = u_B (1 + u^2 - 1/(k z_R)),
    u_B = b k z_R/a (F7; fixed point); on the axis at u (F2, F4, F5 differentiated by hand):

        m Omega_rho^2 = E0^2 (a - u b) / (w0^2 (1+u^2)^2),
        m Omega_z^2 = a E0^2 (1 - 3u^2) / (2 z_R^2 (1+u^2)^3)
                      + b E0^2 u (k z_R - 2/(1+u^2)) / (z_R^2 (1+u^2)^2),

    the conservative closed forms of focus.closed_form_com_frequencies plus the scattering
    force's stiffness -dF_scat/dq (its u b and b u (k z_R - ...) terms)."""
    alpha = np.sort(np.linalg.eigvalsh(body.alpha))[::-1]
    c2, s2 = math.cos(trap.ellipticity) ** 2, math.sin(trap.ellipticity) ** 2
    a = c2 * alpha[0] + s2 * alpha[1]
    b = (2 * math.pi / trap.wavelength) ** 3 * (c2 * alpha[0] ** 2 + s2 * alpha[1] ** 2)
    b /= 6 * math.pi * sc.epsilon_0
    k, zr, w0 = 2 * math.pi / trap.wavelength, rayleigh_range(trap), trap.waist
    e2 = trap.field_amplitude**2
    u_b = b * k * zr / a
    u = u_b
    for _ in range(200):
        u = u_b * (1 + u * u - 1 / (k * zr))
    g = 1 + u * u
    wr2 = e2 * (a - u * b) / (w0**2 * g**2)
    wz2 = a * e2 * (1 - 3 * u * u) / (2 * zr**2 * g**3) + b * e2 * u * (k * zr - 2 / g) / (
        zr**2 * g**2
    )
    return np.sqrt(np.array([wr2, wr2, wz2]) / body.mass), u * zr


def _check_against_focus(q: dict, cfg) -> None:
    """info's values are nanorotor.focus's on cfg.particle.build() and cfg.trap.build()
    (1e-15), and the closed forms of the second route (1e-9)."""
    particle, trap = cfg.particle.build(), cfg.trap.build()
    w = q["com_frequencies"]
    off = q["equilibrium_offset"]
    assert w["unit"] == "rad/s" and off["unit"] == "m"
    assert q["com_note"]["value"] == COM_THEORY_NOTE
    np.testing.assert_allclose(w["value"], fc.com_frequencies(particle, trap), rtol=1e-15)
    np.testing.assert_allclose(off["value"], fc.equilibrium_offset(particle, trap), rtol=1e-15)
    body, _ = fc.as_focus_body(particle)
    w2, z_d = _closed_forms(body, trap)
    np.testing.assert_allclose(w["value"], w2, rtol=1e-9)
    assert off["value"][:2] == [0.0, 0.0]
    assert off["value"][2] == pytest.approx(z_d, rel=1e-9)


def test_default_config_com_is_the_laser_focus_theory(tmp_path):
    """The built-in defaults (omega given: the symmetric top's shortcut): info's COM numbers are
    the focus theory with the laser's own E0 (power, NA, wavelength), equal to the System's
    (whose trap carries angular_frequency, ignored by trap.field_amplitude) and *not* those of
    the general engine's trap rescaled to omega; z_d/z_R in the paper's 0.14-0.16 (Appendix B);
    the closed form at the focus within the 5 % that nanorotor.focus states (the offset and the
    scattering stiffness move them by ~u_d^2)."""
    q = _info_json(tmp_path, None)
    cfg = load_config(None)
    assert cfg.trap.angular_frequency is not None
    _check_against_focus(q, cfg)
    w, off = q["com_frequencies"]["value"], q["equilibrium_offset"]["value"]
    np.testing.assert_allclose(w, fc.com_frequencies(cfg.system()), rtol=1e-15)
    trap = cfg.trap.build()
    assert 0.14 <= off[2] / rayleigh_range(trap) <= 0.16
    assert w[0] == w[1] and w[2] < w[0]
    np.testing.assert_allclose(
        w, fc.closed_form_com_frequencies(cfg.particle.build(), trap), rtol=0.05
    )
    # the rescaled field of the rotation-only shortcut would give other numbers: Omega scales
    # as E0 (z_d does not depend on E0), so by the rescaling's 9.5 %
    from nanorotor.rigid_system import symmetric_top_trap

    rescaled = symmetric_top_trap(cfg.particle.build(), trap)
    ratio = rescaled.field_amplitude / trap.field_amplitude
    assert abs(ratio - 1) > 0.05
    w_wrong = fc.com_frequencies(cfg.particle.build(), rescaled)
    np.testing.assert_allclose(np.divide(w_wrong, w), ratio, rtol=1e-9)


@pytest.mark.parametrize("ellipticity", [0.0, 0.39])
def test_asymmetric_rigid_body(tmp_path, ellipticity):
    """The asymmetric example body (trap.field_amplitude given), linear and elliptical light."""
    data = _with_ellipticity(ASYMMETRIC, ellipticity)
    q = _info_json(tmp_path, data)
    _check_against_focus(q, parse_config(data))
    w = q["com_frequencies"]["value"]
    assert w[0] == pytest.approx(w[1], rel=1e-12)  # paraxial: Omega_x = Omega_y


def test_cluster(tmp_path):
    """A bent three-sphere cluster (its polarizability solved; the laser's E0)."""
    q = _info_json(tmp_path, CLUSTER)
    _check_against_focus(q, parse_config(CLUSTER))


def test_a_focus_that_cannot_trap_gives_nulls_and_a_note(tmp_path):
    """NA 0.1: the scattering force beats the axial gradient force (as tests/test_focus.py):
    nulls, the reason in com_note, exit 0, the text table too; a body larger than the waist
    likewise."""
    data = {"trap": {"numerical_aperture": 0.1}}
    q = _info_json(tmp_path, data)
    assert q["com_frequencies"]["value"] is None and q["equilibrium_offset"]["value"] is None
    note = q["com_note"]["value"]
    assert "does not trap" in note and "scattering" in note
    res = _info(tmp_path, data)
    assert res.exit_code == 0, res.output
    assert "com_note" in res.output and "does not trap" in res.output
    big = {"particle": {"radius": "400 nm"}, "trap": {"numerical_aperture": 0.45}}
    q = _info_json(tmp_path, big)
    assert q["com_frequencies"]["value"] is None
    assert "larger than the beam waist" in q["com_note"]["value"]


def test_text_table_rows(tmp_path):
    """The text table carries the two rows in SI (as the table's other rows)."""
    res = _info(tmp_path, None)
    assert res.exit_code == 0, res.output
    lines = {ln.split("│")[1].strip(): ln for ln in res.output.splitlines() if ln.count("│") >= 3}
    assert (
        "rad/s" in lines["com_frequencies"] and "[0, 0, 3.56068e-07]" in lines["equilibrium_offset"]
    )
    assert "focus theory" in lines["com_note"]


def test_the_scipy_free_root_and_assignment_of_the_focus():
    """``info`` keeps scipy.optimize unimported (tests/test_startup.py): nanorotor.focus finds
    the axial zero by its own bracketing and assigns the modes over the 720 orderings. Against
    scipy.optimize here: brentq's zero (1e-14 relative) and linear_sum_assignment on random
    costs (equal)."""
    from scipy.optimize import brentq, linear_sum_assignment

    cfg = load_config(None)
    body, _ = fc.as_focus_body(cfg.particle.build())
    for trap in (cfg.trap.build(), parse_config(ASYMMETRIC).trap.build()):
        R0 = fc.orientational_equilibrium(body, trap)
        args = (body, R0, trap, None, True, False)
        u = fc.check_trappable(body, trap)
        want = brentq(fc._on_axis_force, 0.0, 1.0, args=args, xtol=1e-16, rtol=1e-15)
        assert u == pytest.approx(want, rel=1e-14)
    rng = np.random.default_rng(5)
    for _ in range(50):
        cost = rng.random((6, 6))
        np.testing.assert_array_equal(fc._assignment(cost), linear_sum_assignment(cost)[1])
