"""The full nonlinear model at small amplitude oscillates at the small-angle normal modes."""

import math

import numpy as np
import pytest
from scipy.optimize import least_squares

from nanorotor.integrators.reference import integrate_reference
from nanorotor.models.small_angle import normal_mode_frequencies
from nanorotor.system import System
from nanorotor.thermal import fixed_states
from nanorotor.trap import Trap


def fit_two_frequencies(t, x, guesses):
    """Least-squares frequencies of x(t) = sum_j a_j cos(w_j t) + b_j sin(w_j t).

    Variable projection: the amplitudes are solved linearly for given frequencies; the
    frequencies are fitted in units of the guess (well-scaled for the optimiser).
    """
    g = np.asarray(guesses, dtype=float)
    tau = t * g.mean()

    def resid(u):
        w = u * g / g.mean()
        M = np.stack([f(wj * tau) for wj in w for f in (np.cos, np.sin)], axis=1)
        coef, *_ = np.linalg.lstsq(M, x, rcond=None)
        return (M @ coef - x) / np.abs(x).max()

    sol = least_squares(resid, np.ones_like(g), xtol=1e-15, ftol=1e-15, gtol=1e-15)
    return np.sort(sol.x * g)


def fft_peaks(t, x, k=2):
    spec = np.abs(np.fft.rfft(x * np.hanning(x.size)))
    w = 2 * math.pi * np.fft.rfftfreq(x.size, t[1] - t[0])
    idx = [i for i in range(1, spec.size - 1) if spec[i] > spec[i - 1] and spec[i] >= spec[i + 1]]
    idx = sorted(idx, key=lambda i: -spec[i])[:k]
    return np.sort(w[idx])


@pytest.mark.parametrize("theta", [0.0, 4 * math.pi / 32])
def test_small_amplitude_frequencies_are_normal_modes(theta):
    s = System(trap=Trap(angular_frequency=2.19e6, ellipticity=theta))
    omega3 = 1.0e6  # rad/s: omega_c = 2.9e5 rad/s, peaks well separated
    st = fixed_states(1, 1e-3, math.pi / 2 - 5e-4, 0.0, 300.0, -800.0, omega3)
    t = np.linspace(0, 3e-4, 6001)
    n, _ = integrate_reference(s, st, t, form="vector")
    xi = n[0, :, 1]
    guesses = fft_peaks(t, xi)
    w_fit = fit_two_frequencies(t, xi, guesses)
    w_plus, w_minus = normal_mode_frequencies(s.omega_xi, s.omega_eta, s.omega_c(omega3))
    # amplitude 1e-3 rad: anharmonic shifts ~ amplitude^2 ~ 1e-6 relative
    np.testing.assert_allclose(w_fit, np.sort([w_minus, w_plus]), rtol=2e-6)
