"""The explicit unit of every numeric config key (config.KEY_UNITS, from the fields' Unit
markers), against the table written out by hand: a key whose unit changes, or a new numeric
key without one, fails here."""

from __future__ import annotations

import pytest

from nanorotor.config import KEY_UNITS, parse_config

EXPECTED = {
    "particle.radius": "m",
    "particle.semi_axis_long": "m",
    "particle.semi_axis_short": "m",
    "particle.density": "kg/m^3",
    "particle.refractive_index": "1",
    "particle.semi_axes": "m",
    "particle.mass": "kg",
    "particle.moments_of_inertia": "kg*m^2",
    "particle.polarizability": "C*m^2/V",
    "particle.feedback_length": "m",
    "trap.field_amplitude": "V/m",
    "environment.rotational_damping": "1/s",
    "initial.body_angular_velocity": "rad/s",
    "trap.wavelength": "m",
    "trap.power": "W",
    "trap.numerical_aperture": "1",
    "trap.ellipticity": "rad",
    "trap.angular_frequency": "rad/s",
    "feedback.strength": "s/m^2",
    "feedback.detection_noise": "1/s^2/Hz",
    "feedback.delay": "s",
    "environment.temperature": "K",
    "environment.pressure": "Pa",
    "environment.gas_temperature": "K",
    "initial.alpha": "rad",
    "initial.beta": "rad",
    "initial.gamma": "rad",
    "initial.alpha_dot": "rad/s",
    "initial.beta_dot": "rad/s",
    "initial.omega3": "rad/s",
    "run.trajectories": "1",
    "run.duration": "s",
    "run.seed": "1",
    "run.chunk_size": "1",
    "output.sample_interval": "s",
    "output.psd_window": "s",
    "output.psd_span": "s",
    "feedback.damping": "1/s",
    "feedback.max_torque": "N*m",
    "feedback.bandpass_center": "rad/s",
    "feedback.bandpass_width": "1/s",
    "measurement.imprecision": "1/Hz",
    "trap.gravity": "m/s^2",
}


def test_key_units_are_the_documented_ones():
    assert {k: v for k, v in KEY_UNITS.items() if k in EXPECTED} == EXPECTED
    # keys that are numbers but not in the hand table must be new: list them here
    extra = set(KEY_UNITS) - set(EXPECTED)
    assert extra <= {"feedback.max_modulation", "run.steps_per_period"}, extra


@pytest.mark.parametrize(
    "key,text,si",
    [
        ("particle.radius", "0.085 um", 85e-9),
        ("trap.power", "0.5 W", 0.5),
        ("feedback.strength", "1e-5 s/um^2", 1e7),
        ("environment.pressure", "1 Torr", 101325.0 / 760.0),
        ("run.duration", "2 ms", 2e-3),
    ],
)
def test_a_unit_string_is_converted_to_the_key_unit(key, text, si):
    section, name = key.split(".")
    value = getattr(getattr(parse_config({section: {name: text}}), section), name)
    assert value == pytest.approx(si, rel=1e-9)
