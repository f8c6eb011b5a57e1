"""Feedback on the computed detector signals ([feedback] detector = "pbs45" | "split")."""

import numpy as np
import pytest

from nanorotor.config import ConfigError, parse_config
from nanorotor.detection import (
    axial_offset_force_balance,
    detector_signal,
    detector_signals,
)
from nanorotor.ensemble import initial_states, integrate_states
from nanorotor.integrators.reference import integrate_reference
from nanorotor.state import axis_from_angles, energy_vector


def _cfg(detector, signal, chi="1e9 s/m^2", n=3, duration="0.5 ms"):
    return parse_config(
        {
            "trap": {"angular_frequency": 2.19e6},
            "feedback": {"signal": signal, "strength": chi, "detector": detector},
            "run": {"trajectories": n, "duration": duration, "seed": 3},
            "output": {"sample_interval": "50 us", "variables": ["energy"]},
        },
        "t",
    )


@pytest.mark.parametrize("detector, key, comp", [("pbs45", "p45", 1), ("split", "px", 2)])
def test_quadratic_form_is_the_integrated_detector_signal(detector, key, comp, rng):
    """q(n) used by the kernel equals (P(n) - P(equilibrium)) / slope of the aperture
    integration (detection.detector_signals) for any orientation, and tends to p_y (p_z)."""
    s = _cfg(detector, {"pbs45": "py", "split": "pz"}[detector]).system()
    form = s.feedback.detector_form
    z = axial_offset_force_balance(s.particle, s.trap)
    a = rng.uniform(-0.4, 0.4, 20)
    b = np.pi / 2 + rng.uniform(-0.4, 0.4, 20)
    P = detector_signals(a, b, particle=s.particle, trap=s.trap, offset=z)[key]
    P0 = detector_signals(0.0, np.pi / 2, particle=s.particle, trap=s.trap, offset=z)[key]
    n = axis_from_angles(a, b)
    np.testing.assert_allclose(detector_signal(n, form), (P - P0) * form[10], rtol=1e-9, atol=1e-12)
    small = axis_from_angles(a * 1e-2, np.pi / 2 + (b - np.pi / 2) * 1e-2)
    ideal = small[:, 0] * small[:, comp]
    np.testing.assert_allclose(
        detector_signal(small, form), ideal, rtol=1e-3, atol=1e-3 * np.abs(ideal).max()
    )


@pytest.mark.parametrize("detector, signal", [("pbs45", "py"), ("split", "pz")])
def test_fast_engine_with_detector_matches_reference(detector, signal):
    cfg = _cfg(detector, signal)
    s = cfg.system()
    st = initial_states(cfg, s, np.arange(3))
    t = cfg.sample_times()
    n1, L1 = integrate_states(cfg, s, st, t)
    n2, L2 = integrate_reference(s, st, t, form="vector")
    e1 = energy_vector(n1, L1, s.inertia_perp, s.depth, 0.0)
    e2 = energy_vector(n2, L2, s.inertia_perp, s.depth, 0.0)
    np.testing.assert_allclose(e1[:, -1], e2[:, -1], rtol=1e-6)
    assert np.any(np.abs(e2[:, -1] / e2[:, 0] - 1) > 1e-2)  # the feedback acted


def test_detector_feedback_cools_like_the_ideal_signal():
    """The calibrated PBS signal differs from p_y only by the scattered-light term (6 % of the
    slope at these angles, quadratic in the angles), so 200 thermal trajectories cooled for 5 ms
    end with mean energies within 5 % of the ideal-signal run (same initial states)."""
    e = {}
    for det in ("ideal", "pbs45"):
        cfg = _cfg(det, "py", chi="1e8 s/m^2", n=200, duration="5 ms")
        s = cfg.system()
        st = initial_states(cfg, s, np.arange(200))
        n, L = integrate_states(cfg, s, st, cfg.sample_times(), workers=2)
        e[det] = energy_vector(n[:, -1], L[:, -1], s.inertia_perp, s.depth, 0.0)
    assert e["pbs45"].mean() == pytest.approx(e["ideal"].mean(), rel=0.05)
    assert e["ideal"].mean() < 0.8 * 602.5


@pytest.mark.parametrize(
    "data, words",
    [
        ({"feedback": {"signal": "xi", "detector": "pbs45"}}, ["detector", "py"]),
        ({"feedback": {"signal": "py", "detector": "split"}}, ["detector", "pz"]),
        ({"feedback": {"signal": "py", "detector": "camera"}}, ["feedback.detector"]),
        (
            {"feedback": {"signal": "py", "detector": "pbs45"}, "trap": {"ellipticity": 0.1}},
            ["linear polarisation"],
        ),
    ],
)
def test_bad_detector_settings_refused(data, words):
    with pytest.raises(ConfigError) as exc:
        parse_config(data, "t")
    for w in words:
        assert w in str(exc.value)
