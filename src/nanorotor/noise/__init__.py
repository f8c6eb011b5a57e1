"""Noise physics: gas damping/diffusion of the rotation and laser shot-noise torque diffusion.

All functions are pure and work in SI units (pressure Pa, temperature K, mass kg, viscosity Pa s).
Pressures and temperatures may also be given as unit strings ("1e-7 Torr", "300 K"), molecular
masses as "28 u" / "28 amu"; see :func:`nanorotor.units.to_si`. The derivations, assumptions and a
table of numbers for the paper's particle are in ``docs/noise.md``.

Conventions
-----------
* Damping rates Gamma (1/s) mean ``dL/dt = -Gamma I omega`` about the respective body axis:
  ``Gamma_perp`` for tumbling about a short axis (I_x), ``Gamma_par`` for spin about the symmetry
  axis (I_z). This is the paper's Gamma_i = tau_i / (I_i Omega_i) (Sec. V).
* Diffusion coefficients D (kg^2 m^4 s^-3) are defined by ``<dL_i dL_j> = 2 D_ij dt``, i.e. the
  white-noise torque has ``<tau_i(t) tau_j(t')> = 2 D_ij delta(t - t')``. Gas:
  D = Gamma I k_B T_gas (fluctuation-dissipation). With this convention the kinetic energy grows
  as ``d<E>/dt = sum_i D_ii / I_i``.

``gas``: gas damping and diffusion; ``shot_noise``: the photon-recoil torque diffusion;
``rigid_noise``: both for a general rigid body (per-axis rates, shot noise from the tensor);
``numbers``: the tables of docs/noise.md for the paper's particle.
"""

from . import rigid_noise as _rigid_noise
from .gas import (
    ALLEN_RAABE,
    GASES,
    Gas,
    epstein_coefficient,
    gas_damping_matrix,
    gas_damping_rates,
    gas_diffusion,
    gas_diffusion_matrix,
    gas_viscosity,
    knudsen_number,
    mean_free_path,
    mean_thermal_speed,
    resolve_gas,
    slip_correction_rotation,
    slip_correction_translation,
    sphere_friction,
    sphere_friction_continuum,
    sphere_friction_free_molecular,
)
from .numbers import paper_numbers
from .rigid_noise import (  # noqa: F401  (re-exported: rigid_noise.__all__, below)
    RigidNoise,
    rigid_gas_diffusion,
    rigid_ou_parameters,
    rigid_shot_matrix,
    rigid_shot_noise_diffusion,
    rigid_shot_noise_heating_rate,
    rigid_shot_parameters,
    shot_noise_constant,
    symmetric_top_damping,
)
from .shot_noise import (
    effective_field_amplitude,
    field_vector,
    photon_scattering_rate,
    polarizability_tensor,
    scattering_torque,
    shot_noise_diffusion,
    shot_noise_heating_rate,
    shot_noise_phonon_rates,
)

__all__ = [
    "Gas",
    "GASES",
    "ALLEN_RAABE",
    "resolve_gas",
    "gas_viscosity",
    "mean_thermal_speed",
    "mean_free_path",
    "knudsen_number",
    "epstein_coefficient",
    "slip_correction_translation",
    "slip_correction_rotation",
    "sphere_friction_free_molecular",
    "sphere_friction_continuum",
    "sphere_friction",
    "gas_damping_rates",
    "gas_diffusion",
    "gas_damping_matrix",
    "gas_diffusion_matrix",
    "polarizability_tensor",
    "field_vector",
    "effective_field_amplitude",
    "photon_scattering_rate",
    "shot_noise_diffusion",
    "shot_noise_heating_rate",
    "shot_noise_phonon_rates",
    "scattering_torque",
    "paper_numbers",
    *_rigid_noise.__all__,  # one list of the general body's names: rigid_noise's own
]
