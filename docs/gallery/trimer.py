# %% [markdown]
# # An asymmetric trimer of spheres
#
# Three touching silica spheres of radii 85, 70 and 60 nm: the second touches the first along
# x, the third touches the first at 100° from that line. Unlike a dumbbell (a symmetric top,
# free to spin about its axis) the trimer has three distinct moments of inertia, and in
# elliptically polarised light (θ = 0.2 rad) all three of its librations are confined. It runs
# on the general rigid-body engine (see *The general rigid body* and *Bodies from their
# geometry*).

# %%
# %matplotlib inline
import math

import matplotlib.pyplot as plt
import numpy as np

import nanorotor

radii = np.array([85e-9, 70e-9, 60e-9])
angle = math.radians(100.0)
centers = np.array(
    [
        [0.0, 0.0, 0.0],
        [radii[0] + radii[1], 0.0, 0.0],
        [(radii[0] + radii[2]) * math.cos(angle), (radii[0] + radii[2]) * math.sin(angle), 0.0],
    ]
)
config = {
    "particle": {
        "shape": "cluster",
        "spheres": [{"center": list(c), "radius": r} for c, r in zip(centers, radii, strict=True)],
        "density": "2000 kg/m^3",
        "refractive_index": 1.458,
    },
    "trap": {"ellipticity": 0.2},
    "feedback": {"signal": "xi+eta+zeta", "strength": "3e9 s/m^2"},
    "run": {"trajectories": 50, "duration": "5 ms", "seed": 1},
    "output": {"sample_interval": "20 us", "variables": ["energy", "mode_energy"]},
}
system = nanorotor.resolve_config(config).system()
moments = np.array(system.particle.moments_of_inertia)
frequencies = np.array(system.libration_frequencies)
print(f"mass {system.particle.mass:.4e} kg")
print("principal moments I_x, I_y, I_z", moments, "kg m^2")
print("small-angle libration frequencies about lab x, y, z", frequencies, "rad/s")

# %% [markdown]
# The moments by hand, as a check: each sphere contributes (2/5) m r² about its own centre plus
# the parallel-axis term m (|d|² 1 − d dᵀ), d its offset from the centre of mass; the principal
# moments are the eigenvalues of the sum.

# %%
masses = 2000.0 * 4 / 3 * math.pi * radii**3
d = centers - masses @ centers / masses.sum()
inertia = sum(
    0.4 * m * r**2 * np.eye(3) + m * (di @ di * np.eye(3) - np.outer(di, di))
    for m, r, di in zip(masses, radii, d, strict=True)
)
by_hand = np.sort(np.linalg.eigvalsh(inertia))[::-1]
print("by hand   ", by_hand)
print("nanorotor ", moments)
print("largest relative difference", np.max(np.abs(by_hand / moments - 1)))

# %% [markdown]
# The frequencies keep clear of the low-order resonances that would exchange energy among the
# modes (ω_z/ω_x, ω_y/ω_x, ω_y/ω_z, (ω_x + ω_z)/ω_y):

# %%
wx, wy, wz = frequencies
print(
    f"w_z/w_x = {wz / wx:.3f}, w_y/w_x = {wy / wx:.3f}, w_y/w_z = {wy / wz:.3f}, "
    f"(w_x + w_z)/w_y = {(wx + wz) / wy:.3f}"
)

# %% [markdown]
# Feedback with the signal `xi+eta+zeta` measures one libration per term — ξ = n_y the one about
# lab z, η = n_z about lab y, ζ = m_z about lab x — and cools all three. Without the ζ term the
# libration about lab x is left alone: its modulation terms oscillate at 2ω_y and 2ω_z, not
# 2ω_x. Both runs start from the same 300 K thermal states (same seed).

# %%
all_three = nanorotor.simulate(config, progress=False)
two = nanorotor.simulate(config, {"feedback.signal": "xi+eta"}, progress=False)

fig, axes = plt.subplots(1, 2, figsize=(12, 4), sharey=True)
for ax, ds, title in ((axes[0], all_three, "xi+eta+zeta"), (axes[1], two, "xi+eta")):
    mean = ds["mode_energy"].mean("trajectory")
    for mode, label in zip(mean["mode"].values, ("x (ζ)", "y (η)", "z (ξ)"), strict=True):
        ax.plot(ds["time"] * 1e3, mean.sel(mode=mode), label=f"about lab {label}")
    ax.set_yscale("log")
    ax.set(xlabel="time (ms)", title=f"signal {title}")
    ax.legend()
axes[0].set_ylabel("mean mode energy (K)")
fig.tight_layout()
plt.show()

# %% [markdown]
# With `xi+eta` the y and z librations cool at first, then stall near 1 K and warm again
# slowly: the nonlinear coupling of the three librations feeds them from the lab-x mode, which
# keeps its 300 K. The small-angle mode energies are also only approximate while the amplitudes
# are large, hence the spikes in the first 0.1 ms.

# %%
for name, ds in (("xi+eta+zeta", all_three), ("xi+eta", two)):
    e = ds["mode_energy"].mean("trajectory")
    start = ", ".join(f"{v:6.1f}" for v in e.isel(time=0).values)
    end = ", ".join(f"{v:.3g}" for v in e.isel(time=-1).values)
    print(f"{name:12s} <E_x, E_y, E_z>: ({start}) K -> ({end}) K after 5 ms")
