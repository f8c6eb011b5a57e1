# %% [markdown]
# # Spectrum against the small-angle theory
#
# Without feedback, a thermal ensemble of the paper's dumbbell librates freely. In elliptically
# polarised light (θ = 4π/32) the two librations have different small-angle frequencies
# (paper Eqs. 27–28),
#
#     ω_ξ = ω √(cos²θ − sin²θ),   ω_η = ω cos θ,
#
# split further into the normal modes ω± by the spin's pseudo-cyclotron frequency ω_c = (I_z/I_x) ω₃
# (Appendix C). The runs below reduce the signals p_y = n_x n_y ≈ ξ and p_z = n_x n_z ≈ η to
# their ensemble-mean Welch PSD while the trajectories run (`[output] psd`), so no series is
# stored: 200 trajectories × 4 ms, sampled every 0.5 µs, 1 ms segments (1 kHz resolution).

# %%
# %matplotlib inline
import math

import matplotlib.pyplot as plt
import numpy as np

import nanorotor
from nanorotor import plot
from nanorotor.models.small_angle import elliptical_frequencies

theta = 4 * math.pi / 32
config = {
    "trap": {"angular_frequency": 2.19e6, "ellipticity": theta},
    "feedback": {"signal": "none"},
    "run": {"trajectories": 200, "duration": "4 ms", "seed": 1},
    "output": {
        "sample_interval": "0.5 us",
        "variables": [],
        "psd": ["p_y", "p_z"],
        "psd_window": "1 ms",
    },
}
omega_xi, omega_eta = elliptical_frequencies(2.19e6, theta)
print(f"small-angle theory: omega_xi = {omega_xi:.5e} rad/s, omega_eta = {omega_eta:.5e} rad/s")

# %% [markdown]
# At 1 K the amplitudes are small and ω_c ~ √(k_B T I_z)/I_x is a few 10³ rad/s, so the peaks
# should sit on ω_ξ and ω_η. At 300 K the librations are large enough (tens of degrees) for
# the sin² potential's anharmonicity to pull the frequencies down, and the thermal spread of ω₃
# broadens them.

# %%
runs = {
    T: nanorotor.simulate(config, {"environment.temperature": T}, progress=False)
    for T in (1.0, 300.0)
}

fig, axes = plt.subplots(1, 2, figsize=(12, 4))
for ax, variable in zip(axes, ("p_y", "p_z"), strict=True):
    plot.spectrum(runs[300.0], variable, ax=ax, theory=False, color="C3")
    plot.spectrum(runs[1.0], variable, ax=ax, theory=True, color="C0")
    ax.legend(ax.lines[:2], ["300 K", "1 K"], loc="lower left")
    ax.set(xlim=(2.4e5, 3.5e5), title=variable)
fig.tight_layout()
plt.show()

# %% [markdown]
# The dotted lines are the run's own small-angle frequencies ω_k/2π (`plot.spectrum(...,
# theory=True)` takes them from the config stored in the Dataset): ω_ξ about lab z (the peak of
# p_y) and ω_η about lab y (the peak of p_z), the same numbers as Eqs. 27–28 above. Each signal
# also shows the other mode's line, weaker, through the coupling ω_c; the small 1 K line of p_z
# near 264 kHz is the combination 2ω_ξ − ω_η, from the cubic term of
# p_z = n_x n_z ≈ η − η(ξ² + η²)/2. Where the peaks are:

# %%
w_x, w_y, w_z = plot.libration_frequencies(runs[1.0])
print(f"config: omega_xi = {w_z:.5e}, omega_eta = {w_y:.5e} rad/s (Eqs. 27-28 above)")
for T, ds in runs.items():
    f = ds["frequency"].values
    for variable, w in (("p_y_psd", w_z), ("p_z_psd", w_y)):
        peak = 2 * math.pi * f[int(np.argmax(ds[variable].values))]
        print(
            f"{T:5g} K  {variable}: peak {peak:.4e} rad/s, theory {w:.4e}, "
            f"{(peak / w - 1) * 100:+.2f} % (resolution {2 * math.pi * f[1] / w * 100:.2f} %)"
        )
