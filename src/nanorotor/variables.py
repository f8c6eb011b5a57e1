"""The results variables: names, units and descriptions (one table; no computation here).

Used by the observables, the results writers, the config's list of allowed variables and the
sweep files. Units follow the netCDF ``units`` attribute convention ("1" for dimensionless).
"""

from __future__ import annotations

__all__ = [
    "SERIES_VARIABLES",
    "SYMMETRIC_TOP_VARIABLES",
    "RIGID_ONLY_VARIABLES",
    "LOOP_VARIABLES",
    "COM_VARIABLES",
    "REDUCIBLE_COMPONENT_VARIABLES",
    "TRAJECTORY_VARIABLES",
    "VARIABLE_ATTRS",
    "COMPONENTS",
]

#: the variables every shape has (the symmetric top's; a general body's through its long axis)
SYMMETRIC_TOP_VARIABLES: tuple[str, ...] = (
    "alpha",
    "beta",
    "energy",
    "p_y",
    "p_z",
    "tip_y",
    "tip_z",
)
#: variables of general bodies only (the symmetric-top engine does not track the spin angle)
RIGID_ONLY_VARIABLES: tuple[str, ...] = ("quaternion", "mode_energy", "occupation")
#: variables of a measured loop ([measurement]; nanorotor.control): the record and the estimate
LOOP_VARIABLES: tuple[str, ...] = ("record", "estimate", "estimate_rate")
#: variables of the centre of mass (trap.beam = "gaussian"; nanorotor.focus)
COM_VARIABLES: tuple[str, ...] = ("position", "velocity", "com_energy")
#: variables over (trajectory, time[, component]) that ``[output] variables`` may select
SERIES_VARIABLES: tuple[str, ...] = (
    *SYMMETRIC_TOP_VARIABLES,
    *RIGID_ONLY_VARIABLES,
    *LOOP_VARIABLES,
    *COM_VARIABLES,
)
#: series with a trailing dimension: its name and the coordinate's labels
COMPONENTS: dict[str, tuple[str, tuple[str, ...]]] = {
    "quaternion": ("component", ("w", "x", "y", "z")),
    "mode_energy": ("mode", ("x", "y", "z")),
    "occupation": ("mode", ("x", "y", "z")),
    "record": ("mode", ("x", "y", "z")),
    "estimate": ("mode", ("x", "y", "z")),
    "estimate_rate": ("mode", ("x", "y", "z")),
    "position": ("axis", ("x", "y", "z")),
    "velocity": ("axis", ("x", "y", "z")),
}
#: series with components that ``statistics``, ``final`` and ``psd`` reduce per component
REDUCIBLE_COMPONENT_VARIABLES: tuple[str, ...] = ("occupation", "position", "velocity")
#: variables over trajectory, always written
TRAJECTORY_VARIABLES: tuple[str, ...] = ("omega3", "clip_count")

VARIABLE_ATTRS: dict[str, dict[str, str]] = {
    "alpha": {"units": "rad", "long_name": "Euler angle alpha (z-y'-z''), in (-pi, pi]"},
    "beta": {"units": "rad", "long_name": "Euler angle beta, in [0, pi]"},
    "energy": {
        "units": "K",
        "long_name": "epsilon = (E - I_z omega3^2/2 - U_min)/k_B, the four cooled DOF",
    },
    "p_y": {"units": "1", "long_name": "p_y / (E0 (alpha_z - alpha_x)) = n_x n_y (Eq. 3)"},
    "p_z": {"units": "1", "long_name": "p_z / (E0 (alpha_z - alpha_x)) = n_x n_z (Eq. 3)"},
    "tip_y": {"units": "1", "long_name": "tip Y/2R = sin(beta) sin(alpha)"},
    "tip_z": {"units": "1", "long_name": "tip Z/2R = cos(beta)"},
    "quaternion": {
        "units": "1",
        "long_name": "unit quaternion (w, x, y, z) rotating body to lab, v_lab = R(q) v_body",
    },
    "mode_energy": {
        "units": "K",
        "long_name": "small-angle energy of the librations about lab x, y, z (Eq. R10')",
    },
    "occupation": {
        "units": "1",
        "long_name": "phonons n_k = E_k/(hbar omega_k) - 1/2 of the librations about lab x, y, "
        "z (docs/modes.md Eq. M3; NaN for a free axis)",
    },
    "record": {
        "units": "rad",
        "long_name": "the measurement record y_k = theta_k + imprecision of the modes about lab "
        "x, y, z, at the sample's time (docs/feedback.md; NaN for a mode not measured)",
    },
    "estimate": {
        "units": "rad",
        "long_name": "the loop's estimate of the mode angles theta_k (docs/feedback.md)",
    },
    "estimate_rate": {
        "units": "rad/s",
        "long_name": "the loop's estimate of the mode rates theta_k' (docs/feedback.md)",
    },
    "position": {
        "units": "m",
        "long_name": "position of the centre of mass (lab x, y, z; the focus at the origin)",
    },
    "velocity": {"units": "m/s", "long_name": "velocity of the centre of mass (lab x, y, z)"},
    "com_energy": {
        "units": "K",
        "long_name": "(m v^2/2 + dr^T K dr/2)/k_B: the centre of mass's small-oscillation energy "
        "above its equilibrium (K the focus's stiffness, nanorotor.focus Eq. F8)",
    },
    "omega3": {
        "units": "rad/s",
        "long_name": "spin rate about the symmetry axis (conserved); a general body: the "
        "initial body angular velocity along its long axis",
    },
    "clip_count": {
        "units": "1",
        "long_name": "number of samples at which 1 + chi R^2 q q' < 0 (m clipped to 0)",
    },
}
