# %% [markdown]
# # One trajectory, early and late
#
# One thermal trajectory of the paper's dumbbell (ω = 2.19 × 10⁶ rad/s, linear polarisation
# along x) cooled for 80 ms with the signal `py` and χ = 10⁷ s/m² — the paper's Fig. 2 and one
# curve of Fig. 3(a). The tip of the long axis, (Y, Z)/2R in the plane transverse to the
# polarisation, is drawn over 0.3 ms at the start and at the end, sampled every 0.1 µs (about
# 30 samples a turn: coarser sampling draws each turn as a polygon whose chords fill the ring).

# %%
# %matplotlib inline
import matplotlib.pyplot as plt
import numpy as np

import nanorotor

ds = nanorotor.simulate(
    {
        "trap": {"angular_frequency": 2.19e6, "ellipticity": 0.0},
        "feedback": {"signal": "py", "strength": "1e7 s/m^2"},
        "run": {"trajectories": 1, "duration": "80 ms", "seed": 1},
        "output": {"sample_interval": "0.1 us", "variables": ["tip_y", "tip_z", "energy"]},
    },
    progress=False,
)
one = ds.isel(trajectory=0)
t = one["time"].values
window = int(round(0.3e-3 / (t[1] - t[0]))) + 1

fig, axes = plt.subplots(1, 3, figsize=(13, 4))
for ax, part, label in (
    (axes[0], slice(0, window), "start"),
    (axes[1], slice(-window, None), "end"),
):
    ax.plot(one["tip_y"].values[part], one["tip_z"].values[part], lw=0.6)
    ax.set_aspect("equal", adjustable="datalim")
    ax.set(xlabel="Y/2R", ylabel="Z/2R")
    ax.set_title(f"tip, {label}: {t[part][0] * 1e3:.2f}–{t[part][-1] * 1e3:.2f} ms")
axes[2].plot(t * 1e3, one["energy"].values, lw=0.6)
axes[2].set(xlabel="time (ms)", ylabel="ε (K)", title="energy of the four cooled DOF")
fig.tight_layout()
plt.show()

# %% [markdown]
# At the start the tip both librates and precesses (a rosette); at the end the libration is
# gone and the tip circles the polarisation axis: the precession mode, which `py` feedback in
# linear light does not cool, keeps its energy, so ε levels off at a plateau. The spread of the
# tip's distance from the axis measures what is left of the libration:

# %%
e = one["energy"].values
print(f"energy: {e[0]:.1f} K at t = 0 -> {e[-1]:.1f} K at {t[-1] * 1e3:g} ms")
for label, part in (("first", slice(0, window)), ("last", slice(-window, None))):
    r = np.hypot(one["tip_y"].values[part], one["tip_z"].values[part])
    print(f"{label} 0.3 ms: relative spread of the tip's distance {r.std() / r.mean():.4f}")
