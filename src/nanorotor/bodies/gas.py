"""Gas damping of a rotating sphere cluster: the friction tensor summed over the spheres.

Each sphere i (radius r_i, centre d_i from the centre of mass) of a cluster rotating at angular
velocity w moves at v_i = w x d_i and spins at w. With the single-sphere translational friction
f_t,i (kg/s) and rotational friction f_r,i (kg m^2/s) of :func:`nanorotor.noise.sphere_friction`
(free-molecular Epstein drag and the diffuse-reflection torque, slip-corrected Stokes in
between, Stokes/Kirchhoff in the continuum), the torque about the centre of mass is

    tau = -Xi w,      Xi = sum_i [ f_t,i (|d_i|^2 1 - d_i d_i^T) + f_r,i 1 ]   (kg m^2/s).

Assumptions, as for the dumbbell model of :mod:`nanorotor.noise` which this generalises (for two
equal touching spheres it is that model exactly): no shadowing or multiple scattering of
molecules between the spheres in the free-molecular regime (each sphere sees the full
Maxwellian flux; shadowing near the contacts is neglected, which overestimates the damping
somewhat), no hydrodynamic interaction in the continuum regime, and the surface at the gas
temperature.

In the body (principal) frame, ``dL/dt = -Xi_body I^-1 L``; when Xi_body is diagonal (every
cluster whose principal axes are also symmetry axes of the sphere arrangement), the damping
rates of the body-axis angular momenta are Gamma_k = Xi_kk / I_k (1/s), the convention of
:func:`nanorotor.noise.gas_damping_rates`. Fluctuation-dissipation gives the torque noise
``<tau_i(t) tau_j(t')> = 2 D_ij delta(t-t')`` with ``D = k_B T_gas Xi``.
"""

from __future__ import annotations

import numpy as np

from .. import constants as sc
from ..noise import sphere_friction
from .body import principal_frame
from .cluster import cluster_inertia_tensor, validate_spheres

__all__ = ["cluster_friction_tensor", "cluster_gas_damping", "cluster_gas_diffusion"]


def cluster_friction_tensor(
    spheres,
    pressure: float,
    gas_temperature: float = 300.0,
    gas="N2",
    *,
    regime: str = "interpolated",
    accommodation: float = 1.0,
    viscosity: float | None = None,
) -> np.ndarray:
    """Rotational friction tensor Xi (kg m^2/s) about the centre of mass, in the cluster's body
    (principal) frame, ``tau = -Xi w``. ``pressure`` in Pa, ``gas_temperature`` in K, ``gas`` and
    the keywords as for :func:`nanorotor.noise.sphere_friction`."""
    centers, radii = validate_spheres(spheres)
    tensor, com = cluster_inertia_tensor(centers, radii, 1.0)
    _, rot = principal_frame(tensor)
    xi = np.zeros((3, 3))
    for c, r in zip(centers, radii, strict=True):
        f_t, f_r = sphere_friction(
            float(r),
            pressure,
            gas_temperature,
            gas,
            regime=regime,
            accommodation=accommodation,
            viscosity=viscosity,
        )
        d = c - com
        xi += f_t * (d @ d * np.eye(3) - np.outer(d, d)) + f_r * np.eye(3)
    return rot @ xi @ rot.T


def cluster_gas_damping(spheres, density: float, pressure: float, *args, **kwargs) -> np.ndarray:
    """The body-frame damping matrix G = Xi_body I^-1 (1/s), ``dL/dt = -G L``; its diagonal
    holds (Gamma_x, Gamma_y, Gamma_z) when Xi_body is diagonal. ``density`` in kg/m^3; the rest
    as for :func:`cluster_friction_tensor`."""
    centers, radii = validate_spheres(spheres)
    tensor, _ = cluster_inertia_tensor(centers, radii, density)
    moments, _ = principal_frame(tensor)
    xi = cluster_friction_tensor(spheres, pressure, *args, **kwargs)
    return xi / moments[None, :]


def cluster_gas_diffusion(
    spheres, pressure: float, gas_temperature: float = 300.0, *args, **kwargs
) -> np.ndarray:
    """Body-frame torque-noise matrix D = k_B T_gas Xi (kg^2 m^4 s^-3), ``<dL_i dL_j> = 2 D_ij dt``
    (fluctuation-dissipation)."""
    xi = cluster_friction_tensor(spheres, pressure, gas_temperature, *args, **kwargs)
    return sc.k * float(gas_temperature) * xi
