"""Small results files that pin the numbers: every route and option the engine has.

``python tests/golden/make_golden.py`` writes them (with the code it is run against);
tests/test_golden.py reruns each case with the code under test and asserts bitwise equality of
every data variable. Regenerate only when a change is *meant* to alter numbers, and say so in the
commit.
"""

from __future__ import annotations

_RUN = {"trajectories": 12, "duration": "100 us", "seed": 7, "chunk_size": 5}
_OUT = {"sample_interval": "2 us"}

CASES: dict[str, dict] = {
    # thermal states, elliptical light, the paper's Fig. 3(d) signal
    "thermal_elliptical": {
        "trap": {"angular_frequency": 2.19e6, "ellipticity": 0.39269908169872414},
        "feedback": {"signal": "xi+eta", "strength": "1e9 s/m^2"},
        "run": _RUN,
        "output": {**_OUT, "variables": ["alpha", "beta", "energy", "p_y", "p_z", "tip_y"]},
    },
    # one fixed initial state for every trajectory, p_y feedback, weak-feedback step rule
    "fixed_initial": {
        "trap": {"angular_frequency": 2.19e6},
        "feedback": {"signal": "py", "strength": "1e7 s/m^2"},
        "initial": {
            "alpha": 0.05,
            "beta": 1.52,
            "gamma": 0.3,
            "alpha_dot": 1.0e5,
            "beta_dot": -2.0e5,
            "omega3": 3.0e5,
        },
        "run": {**_RUN, "trajectories": 3},
        "output": {**_OUT, "variables": ["energy", "p_y", "tip_z"]},
    },
    # a chi schedule with the p_z and p_y + p_z signals, a modulation limit
    "schedule_pz": {
        "trap": {"angular_frequency": 2.19e6, "ellipticity": 0.2},
        "feedback": {
            "signal": "pz",
            "strength": "1e8 s/m^2",
            "schedule": [
                {"time": "30 us", "strength": "1e10 s/m^2"},
                {"time": "60 us", "strength": "1e11 s/m^2"},
            ],
        },
        "run": _RUN,
        "output": {**_OUT, "variables": ["energy", "p_z"]},
    },
    "schedule_pypz_limited": {
        "trap": {"angular_frequency": 2.19e6},
        "feedback": {
            "signal": "py+pz",
            "strength": "1e10 s/m^2",
            "max_modulation": 0.3,
            "schedule": [{"time": "50 us", "strength": "1e9 s/m^2"}],
        },
        "run": _RUN,
        "output": {**_OUT, "variables": ["energy", "p_y"]},
    },
    # gas at two pressures and shot noise, ideal xi / eta feedback
    "noise_gas_shot": {
        "particle": {"polarizability_model": "spheroid"},  # the model the files were made with
        "trap": {"angular_frequency": 2.19e6, "ellipticity": 0.3},
        "feedback": {"signal": "eta", "strength": "1e9 s/m^2"},
        "environment": {"pressure": "10 Torr", "gas": "air"},
        "noise": {"shot_noise": True},
        "run": _RUN,
        "output": {**_OUT, "variables": ["energy", "p_z"]},
    },
    "noise_shot_only": {
        "particle": {"polarizability_model": "spheroid"},  # the model the files were made with
        "feedback": {"signal": "xi", "strength": "1e8 s/m^2"},
        "noise": {"shot_noise": True},
        "trap": {"ellipticity": 0.1},
        "run": _RUN,
        "output": {**_OUT, "variables": ["energy"]},
    },
    # lab feedback: the computed 45-degree PBS signal, detection noise and a delay
    "detector_pbs45": {
        "particle": {"polarizability_model": "spheroid"},  # the model the files were made with
        "trap": {"angular_frequency": 2.19e6},
        "feedback": {
            "signal": "py",
            "strength": "1e9 s/m^2",
            "detector": "pbs45",
            "detection_noise": "1e3 1/s^2/Hz",
            "delay": "1.5 us",
        },
        "environment": {"pressure": "1e-3 Torr"},
        "run": _RUN,
        "output": {**_OUT, "variables": ["energy", "p_y"]},
    },
    "detector_split": {
        "particle": {"polarizability_model": "spheroid"},  # the model the files were made with
        "trap": {"angular_frequency": 2.19e6},
        "feedback": {"signal": "pz", "strength": "1e9 s/m^2", "detector": "split"},
        "run": _RUN,
        "output": {**_OUT, "variables": ["energy", "p_z"]},
    },
    # the reference routes (scipy DOP853; RK4 + Gaussian increments with noise)
    "reference_ode": {
        "trap": {"angular_frequency": 2.19e6, "ellipticity": 0.2},
        "feedback": {"signal": "xi+eta", "strength": "1e9 s/m^2"},
        "run": {**_RUN, "trajectories": 2, "duration": "20 us", "method": "reference"},
        "output": {**_OUT, "variables": ["energy", "p_y"]},
    },
    "reference_sde": {
        "trap": {"angular_frequency": 2.19e6},
        "feedback": {"signal": "py", "strength": "1e8 s/m^2"},
        "environment": {"pressure": "1 Torr"},
        "run": {**_RUN, "trajectories": 2, "duration": "10 us", "method": "reference"},
        "output": {**_OUT, "variables": ["energy"]},
    },
    # general rigid bodies (the quaternion engine): an ellipsoid, a sphere cluster, a body given
    # by its tensors at pressure with shot noise, and a chi schedule
    "rigid_ellipsoid": {
        "particle": {
            "shape": "ellipsoid",
            "semi_axes": ["150 nm", "90 nm", "60 nm"],
            "density": "2200 kg/m^3",
        },
        "trap": {"ellipticity": 0.2},
        "feedback": {"signal": "xi+eta+zeta", "strength": "1e9 s/m^2"},
        "run": {**_RUN, "trajectories": 6},
        "output": {**_OUT, "variables": ["energy", "quaternion", "mode_energy", "p_y"]},
    },
    "rigid_cluster": {
        "particle": {
            "shape": "cluster",
            "spheres": [
                {"center": ["-60 nm", "0 nm", "0 nm"], "radius": "60 nm"},
                {"center": ["45 nm", "0 nm", "0 nm"], "radius": "45 nm"},
                {"center": ["45 nm", "90 nm", "0 nm"], "radius": "45 nm"},
            ],
        },
        "trap": {"ellipticity": 0.3},
        "feedback": {"signal": "xi+eta", "strength": "1e9 s/m^2"},
        "run": {**_RUN, "trajectories": 6},
        "output": {**_OUT, "variables": ["energy", "mode_energy", "tip_z"]},
    },
    "rigid_pressure_shot": {
        "particle": {
            "shape": "rigid",
            "mass": "2.06e-17 kg",
            "moments_of_inertia": [1.0e-31, 0.8e-31, 0.3e-31],
            "polarizability": [3.0e-32, 3.3e-32, 4.3e-32],
            "feedback_length": "85 nm",
        },
        "trap": {"ellipticity": 0.2},
        "feedback": {"signal": "xi+eta+zeta", "strength": "1e9 s/m^2"},
        "environment": {"pressure": "1 Torr", "rotational_damping": [40.0, 60.0, 50.0]},
        "noise": {"shot_noise": True},
        "run": {**_RUN, "trajectories": 6},
        "output": {**_OUT, "variables": ["energy", "quaternion"]},
    },
    "rigid_schedule": {
        "particle": {
            "shape": "ellipsoid",
            "semi_axes": ["150 nm", "90 nm", "60 nm"],
            "density": "2200 kg/m^3",
        },
        "trap": {"ellipticity": 0.2},
        "feedback": {
            "signal": "zeta",
            "strength": "1e8 s/m^2",
            "schedule": [{"time": "40 us", "strength": "4e8 s/m^2"}],
        },
        "run": {**_RUN, "trajectories": 4},
        "output": {**_OUT, "variables": ["energy", "mode_energy"]},
    },
}

#: a small sweep (two parameters, grid)
SWEEP_BASE = {
    "feedback": {"signal": "py", "strength": "1e9 s/m^2"},
    "trap": {"angular_frequency": 2.19e6},
    "run": {"trajectories": 4, "duration": "40 us", "seed": 3, "chunk_size": 2},
    "output": {"sample_interval": "4 us", "variables": ["energy"]},
}
SWEEP_SPEC = {
    "mode": "grid",
    "trap.ellipticity": [0.0, 0.3],
    "feedback.strength": ["1e8 s/m^2", "1e10 s/m^2"],
}
