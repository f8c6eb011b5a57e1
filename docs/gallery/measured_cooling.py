# %% [markdown]
# # Cooling towards the ground state with a measured loop
#
# The paper's dumbbell at 1e-6 Pa, its two librations recorded at a detection efficiency η with
# the quantum-limited imprecision and its backaction (the photon recoil), estimated by a Kalman
# filter and cold-damped by a torque (see *Measurement and feedback*). The run starts from a
# thermal state at 0.3 mK (about 20 phonons per libration) and, over a few milliseconds, the
# occupation falls to the
# steady state that the linear theory of the loop predicts; `nanorotor info` prints the same
# prediction per mode.

# %%
# %matplotlib inline
import matplotlib.pyplot as plt
import numpy as np

import nanorotor
from nanorotor.control import linear
from nanorotor.integrators.fast_rigid import rigid_step

base = {
    "environment": {"pressure": "1e-6 Pa", "temperature": "3e-4 K", "gas_temperature": "300 K"},
    "run": {"trajectories": 200, "duration": "8 ms", "seed": 1},
    "output": {"sample_interval": "10 us", "variables": ["occupation"]},
}
runs = {}
for eta in (0.01, 0.1, 1.0):
    config = {
        **base,
        "measurement": {"efficiency": eta},
        "feedback": {"law": "lqg", "estimator": "kalman", "control_cost": "optimal"},
    }
    runs[eta] = (nanorotor.resolve_config(config), nanorotor.simulate(config, progress=False))
print(runs[0.1][1])

# %% [markdown]
# The linear theory of each libration at the loop's sample time (the kernel's step): the
# steady state of the configured law, and the weak-measurement limit (√(Γ_tot/Γ_meas) − 1)/2.

# %%
theory = {}
for eta, (cfg, _) in runs.items():
    system = cfg.system()
    dt, _ = rigid_step(
        system.rotor, system.feedback, cfg.output.sample_interval, temperature=system.temperature
    )
    mode = system.loop.modes[0]  # y; the z libration is its twin
    estimator, gain = system.loop.design(mode, dt)
    model = mode.model(dt)
    theory[eta] = linear.steady_state(model, estimator, gain).occupation
    print(
        f"eta = {eta:<5g} Gamma_meas = {model.measurement_rate:8.1f}/s  "
        f"Gamma_tot = {model.heating_rate:7.1f}/s  theory n = {theory[eta]:.3f}  "
        f"limit = {linear.weak_measurement_limit(model):.3f}"
    )

# %%
fig, ax = plt.subplots(figsize=(7, 4))
for (eta, (_, ds)), color in zip(runs.items(), ("C0", "C1", "C2"), strict=True):
    t = ds.time.values * 1e3
    n = ds.occupation.sel(mode=["y", "z"]).mean(dim=("trajectory", "mode"))
    ax.plot(t, n, color=color, label=f"η = {eta:g}")
    ax.axhline(theory[eta], color=color, ls="--", lw=1)
ax.set_yscale("log")
ax.set_xlabel("time (ms)")
ax.set_ylabel("occupation (phonons), mean of y and z")
ax.set_title("LQG on the Kalman estimate; dashed: linear theory")
ax.legend()
plt.show()

# %% [markdown]
# The simulated steady state against the theory: each trajectory's occupation averaged over the
# last three milliseconds, then the mean over trajectories and its standard error. The three
# runs share their seed (the same initial states and noise streams), so their deviations from
# the theory are correlated; `tests/test_closed_loop.py` makes the check with 1,000
# trajectories per case.

# %%
for eta, (_, ds) in runs.items():
    late = ds.occupation.sel(mode=["y", "z"], time=slice(5e-3, None)).mean(dim=("time", "mode"))
    mean, se = float(late.mean()), float(late.std(ddof=1)) / np.sqrt(late.size)
    print(f"eta = {eta:<5g} simulated {mean:.3f} ± {se:.3f}   theory {theory[eta]:.3f}")
