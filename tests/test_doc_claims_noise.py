"""The numbers of docs/noise.md that no other test checks, each by a second route: kinetic
theory scalings with published molar masses, the mean free path from the CRC Handbook's
viscosity, and the textbook photon-recoil chain (Rayleigh cross-section, photon rate, hbar^2
per photon). C_t = 1.99 and C_r = 4.87 are checked in tests/test_noise.py
(test_atmospheric_pressure_numbers, against Allen & Raabe's fit and a rewrite of the
interpolation), the 0.182 and 0.1155 K/s shot-noise rates there too
(test_paper_shot_noise_numbers)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import constants as sc

from nanorotor import noise
from nanorotor.particle import Dumbbell
from nanorotor.trap import Trap

PAPER = Dumbbell(85e-9, 2000.0, 1.458)
#: molar masses (g/mol): IUPAC atomic weights (N2 = 2 x 14.0067, He 4.002602) and the U.S.
#: Standard Atmosphere (1976) dry air, 28.9644
M_N2, M_AIR, M_HE = 28.0134, 28.9644, 4.002602


@pytest.mark.parametrize("pressure", ["1e-3 Torr", "1e-7 Torr"])
def test_air_and_helium_rates_in_the_free_molecular_regime(pressure):
    """docs/noise.md: "In air the rates are about 1.7 % higher. In He they are 0.38x the N2
    values in the free-molecular regime." Epstein drag is p sqrt(m) times a gas-independent
    factor (sigma = 1), so Gamma_gas/Gamma_N2 = sqrt(m_gas/m_N2) = 1.0168 and 0.3780 at the same
    p and T, for both rates; the library agrees to 1e-6 at Kn ~ 6e5 and above."""
    n2 = noise.gas_damping_rates(PAPER, pressure, 300.0, "N2")
    for gas, M in (("air", M_AIR), ("He", M_HE)):
        got = noise.gas_damping_rates(PAPER, pressure, 300.0, gas)
        expected = math.sqrt(M / M_N2)
        for g, g0 in zip(got, n2, strict=True):
            assert g / g0 == pytest.approx(expected, rel=1e-6)
    assert round(100 * (math.sqrt(M_AIR / M_N2) - 1), 1) == 1.7
    assert round(math.sqrt(M_HE / M_N2), 2) == 0.38


def test_air_and_helium_at_760_torr_differ_from_the_free_molecular_ratio():
    """At 760 Torr (Kn ~ 0.8) the ratios are not the Epstein ones (docs/noise.md gives them
    separately, 1.8-2.2 % and 0.39-0.47): the viscosity, not sqrt(m), sets the continuum part.
    Checked against the continuum limit's ratio mu_gas/mu_N2 from the CRC Handbook viscosities
    (18.6, 19.9 vs 17.9 uPa s at 300 K): each 760 Torr ratio lies between the free-molecular
    and the continuum one."""
    n2 = noise.gas_damping_rates(PAPER, "760 Torr", 300.0, "N2")
    for gas, M, mu in (("air", M_AIR, 18.6e-6), ("He", M_HE, 19.9e-6)):
        got = noise.gas_damping_rates(PAPER, "760 Torr", 300.0, gas)
        lo, hi = sorted((math.sqrt(M / M_N2), mu / 17.9e-6))
        for g, g0 in zip(got, n2, strict=True):
            assert lo < g / g0 < hi, (gas, g / g0, lo, hi)
    air = np.asarray(noise.gas_damping_rates(PAPER, "760 Torr", 300.0, "air")) / np.asarray(n2)
    he = np.asarray(noise.gas_damping_rates(PAPER, "760 Torr", 300.0, "He")) / np.asarray(n2)
    assert 1.017 < min(air) and max(air) < 1.023  # "1.8-2.2 %"
    assert 0.385 < min(he) and max(he) < 0.475  # "0.39-0.47"


def test_knudsen_number_one_at_590_torr():
    """docs/noise.md: "Kn = 1 at 590 Torr" (R = 85 nm, N2, 300 K). Kn = lambda/R with the
    viscosity mean free path lambda = (mu/p) sqrt(pi k_B T/(2 m)) and the CRC Handbook's
    mu(N2, 300 K) = 17.9 uPa s: Kn = 1 at p = (mu/R) sqrt(pi k_B T/(2 m)), which is 590 Torr
    to the doc's 2 digits (within 1 %); the library's Kn there is 1 within 0.5 %."""
    m = M_N2 * 1e-3 / sc.N_A
    p_star = 17.9e-6 / PAPER.radius * math.sqrt(math.pi * sc.k * 300.0 / (2 * m))
    assert p_star / sc.torr == pytest.approx(590, rel=0.01)
    assert noise.knudsen_number(PAPER, 590 * sc.torr, 300.0, "N2") == pytest.approx(1, rel=0.005)


def _textbook_heating_rate(omega: float | None) -> tuple[float, float]:
    """(d<eps>/dt in K/s, omega in rad/s) at n = x, linear light, 500 mW, 1550 nm, NA 0.45:
    I0 = 2P/(pi w0^2), w0 = lambda/(pi NA); sigma = k^4 alpha_z^2/(6 pi eps0^2) (Jackson 9.24),
    Gamma_sc = sigma I0/(hbar c k), each photon hbar^2 (Delta alpha/alpha_z)^2 about each short
    axis (as in tests/test_noise.py). E0 from the laser, or (omega given) from A = I_x omega^2/2
    = Delta alpha E0^2/4."""
    a_perp, a_par = PAPER.polarizability  # checked against the ellipsoid quadrature elsewhere
    d_alpha = a_par - a_perp
    lam, P, NA = 1550e-9, 0.5, 0.45
    k = 2 * math.pi / lam
    I_x = PAPER.moment_of_inertia_perp
    w0 = lam / (math.pi * NA)
    if omega is None:
        i0 = 2 * P / (math.pi * w0**2)
        e0_sq = 2 * i0 / (sc.c * sc.epsilon_0)
        omega = math.sqrt(d_alpha * e0_sq / (2 * I_x))
    else:
        e0_sq = 4 * (I_x * omega**2 / 2) / d_alpha
        i0 = sc.c * sc.epsilon_0 * e0_sq / 2
    sigma = k**4 * a_par**2 / (6 * math.pi * sc.epsilon_0**2)
    gamma_sc = sigma * i0 / (sc.hbar * sc.c * k)
    return sc.hbar**2 * gamma_sc * (d_alpha / a_par) ** 2 / (I_x * sc.k), omega


def test_shot_noise_quanta_per_second():
    """docs/noise.md table: 8.7e3 quanta/s (4.3e3 per mode) with the laser's E0 (omega =
    2.75e6 rad/s) and 6.9e3 (3.5e3 per mode) with E0 consistent with omega = 2.19e6: the
    textbook heating rate (K/s) times k_B/(hbar omega), split equally between the two modes
    at linear polarisation. The library's per-mode rates agree to 1e-6."""
    for omega, total, per_mode in ((None, 8.7e3, 4.3e3), (2.19e6, 6.9e3, 3.5e3)):
        rate, w = _textbook_heating_rate(omega)
        quanta = rate * sc.k / (sc.hbar * w)
        assert quanta == pytest.approx(total, abs=0.05e3)
        assert quanta / 2 == pytest.approx(per_mode, abs=0.05e3)
        trap = Trap() if omega is None else Trap(angular_frequency=omega)
        lib = noise.shot_noise_phonon_rates(PAPER, trap)
        assert lib[0] == pytest.approx(quanta / 2, rel=1e-6)
        assert lib[1] == pytest.approx(quanta / 2, rel=1e-6)


def test_gas_and_shot_noise_cross_near_3_to_5e_8_torr():
    """docs/noise.md: gas diffusion heats the libration at 2 Gamma_perp T = 0.34 K/s at 1e-7 Torr,
    about 2-3x the shot-noise rate, so "the two sources cross near 3-5e-8 Torr". Gamma_perp
    from the free-molecular closed form of the dumbbell, (5/14)(3 + pi/4)(8/pi) p/(rho R vbar)
    (two Epstein spheres at distance R plus their rotation, sigma = 1; checked by direct
    integration in tests/test_noise.py), vbar = sqrt(8 k_B T/(pi m)); it is linear in p, so the
    crossing is p* = 1e-7 Torr x (shot rate)/(gas rate at 1e-7 Torr): 5.4e-8 Torr with the
    laser's E0 and 3.4e-8 Torr with omega = 2.19e6, both in 3-5.5e-8."""
    m = M_N2 * 1e-3 / sc.N_A
    vbar = math.sqrt(8 * sc.k * 300.0 / (math.pi * m))
    p = 1e-7 * sc.torr
    g_perp = 5 / 14 * (3 + math.pi / 4) * 8 / math.pi * p / (PAPER.density * PAPER.radius * vbar)
    gas = 2 * g_perp * 300.0
    assert gas == pytest.approx(0.34, abs=0.005)
    assert noise.gas_damping_rates(PAPER, p, 300.0, "N2")[0] == pytest.approx(g_perp, rel=1e-6)
    crossings = []
    for omega in (None, 2.19e6):
        shot, _ = _textbook_heating_rate(omega)
        assert 1.8 < gas / shot < 3.0  # "about 2-3x"
        crossings.append(1e-7 * shot / gas)
    assert 3e-8 <= min(crossings) and max(crossings) <= 5.5e-8, crossings
