"""What is trapped: rigid bodies from their geometry (SI units throughout).

* :class:`RigidBody` -- mass, principal moments, rotation geometry -> body frame, body-frame
  polarizability tensor (:mod:`.body`), and :func:`libration_frequencies` in the trap.
* :func:`ellipsoid` -- exact inertia and depolarisation-factor polarizability (:mod:`.ellipsoid`).
* :func:`cluster`, :func:`dumbbell` -- sphere clusters: exact inertia, polarizability by
  converged coupled multipoles (:mod:`.cluster`, :mod:`.multipole`).
* :func:`cluster_friction_tensor` and friends -- gas damping summed over spheres (:mod:`.gas`).
* :func:`ellipsoid_friction_tensor` and friends -- free-molecular gas damping of an ellipsoid by
  surface integration (:mod:`.ellipsoid_gas`).

:mod:`.dda` is an independent discrete-dipole solver used to check the others. Methods,
references and the measured accuracy are in docs/bodies.md.
"""

from .body import RigidBody, libration_frequencies, principal_frame
from .cluster import (
    TOUCH_RTOL,
    cluster,
    cluster_frame,
    cluster_inertia_tensor,
    cluster_mass,
    cluster_polarizability,
    dumbbell,
    validate_spheres,
)
from .ellipsoid import depolarization_factors, ellipsoid, ellipsoid_polarizability
from .ellipsoid_gas import (
    ellipsoid_friction_tensor,
    ellipsoid_gas_damping,
    ellipsoid_gas_diffusion,
)
from .gas import cluster_friction_tensor, cluster_gas_damping, cluster_gas_diffusion

__all__ = [
    "RigidBody",
    "libration_frequencies",
    "principal_frame",
    "TOUCH_RTOL",
    "cluster",
    "cluster_frame",
    "cluster_inertia_tensor",
    "cluster_mass",
    "cluster_polarizability",
    "dumbbell",
    "validate_spheres",
    "depolarization_factors",
    "ellipsoid",
    "ellipsoid_polarizability",
    "cluster_friction_tensor",
    "cluster_gas_damping",
    "cluster_gas_diffusion",
    "ellipsoid_friction_tensor",
    "ellipsoid_gas_damping",
    "ellipsoid_gas_diffusion",
]
