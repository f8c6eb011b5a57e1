"""The noise numbers for the paper's particle and trap (docs/noise.md tables)."""

from __future__ import annotations

import math

from .. import constants as sc
from ..particle import Dumbbell
from ..trap import Trap
from .gas import (
    _REGIMES,
    gas_damping_rates,
    gas_diffusion,
    knudsen_number,
    mean_free_path,
)
from .shot_noise import (
    effective_field_amplitude,
    photon_scattering_rate,
    shot_noise_diffusion,
    shot_noise_heating_rate,
    shot_noise_phonon_rates,
)

__all__ = ["paper_numbers"]


def paper_numbers(gas: str = "N2", gas_temperature: float = 300.0) -> dict[str, object]:
    """Numbers for the paper's dumbbell (R = 85 nm, rho = 2000 kg/m^3, n = 1.458) in the paper's
    trap (1550 nm, 500 mW, NA 0.45): gas damping at 760, 1e-3, 1e-7 Torr and shot noise, both with
    E0 from the laser and with E0 consistent with omega = 2.19e6 rad/s."""
    d = Dumbbell(85e-9, 2000.0, 1.458, "spheroid")  # the model of the noise.md tables
    out: dict[str, object] = {}
    for torr in (760.0, 1e-3, 1e-7):
        p = torr * sc.torr
        row = {
            "pressure_Pa": p,
            "mean_free_path_m": mean_free_path(p, gas_temperature, gas),
            "knudsen": knudsen_number(d, p, gas_temperature, gas),
        }
        for regime in _REGIMES:
            row[regime] = gas_damping_rates(d, p, gas_temperature, gas, regime=regime)
        row["diffusion"] = gas_diffusion(d, p, gas_temperature, gas)
        out[f"{torr:g} Torr"] = row
    for label, trap in (("laser", Trap()), ("omega=2.19e6", Trap(angular_frequency=2.19e6))):
        I = d.moment_of_inertia_perp
        w = math.sqrt(2.0 * trap.depth(d.polarizability_anisotropy, I) / I)
        rate = shot_noise_heating_rate(d, trap)
        out[f"shot noise ({label})"] = {
            "E0_V_per_m": effective_field_amplitude(d, trap),
            "omega_rad_s": w,
            "scattering_rate_per_s": photon_scattering_rate(d, trap),
            "D_perp": shot_noise_diffusion(d, trap)[1, 1],
            "heating_K_per_s": rate,
            "phonons_per_s_total": rate * sc.k / (sc.hbar * w),
            "phonon_rates_xi_eta": shot_noise_phonon_rates(d, trap),
        }
    return out


if __name__ == "__main__":  # pragma: no cover
    import pprint

    pprint.pprint(paper_numbers())
