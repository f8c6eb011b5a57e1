# %% [markdown]
# # Cooling the paper's dumbbell
#
# Two touching silica spheres (R = 85 nm, 2000 kg/m³) librate in a 1550 nm trap at the paper's
# ω = 2.19 × 10⁶ rad/s. Parametric feedback modulates the laser power,
# m(t) = max(0, 1 + χ R² q q̇), with χ = 10⁷ s/m² for 80 ms, from thermal states at 300 K —
# the workload of the paper's Fig. 3, on a few hundred trajectories instead of 12,000.
#
# * **linear polarisation, signal `py`** (q = p_y = n_x n_y): one of the two normal modes is
#   cooled, the other (the precession) is not, so the energy falls to a plateau;
# * **elliptical polarisation θ = 4π/32, signal `xi+eta`**: both modes cool.
#
# The band is the ensemble's 5–95 % range at each time, the line its mean.

# %%
# %matplotlib inline
import math

import matplotlib.pyplot as plt

import nanorotor
from nanorotor import plot

base = {
    "trap": {"angular_frequency": 2.19e6},
    "feedback": {"signal": "py", "strength": "1e7 s/m^2"},
    "environment": {"temperature": 300.0},
    "run": {"trajectories": 300, "duration": "80 ms", "seed": 1},
    "output": {"sample_interval": "0.2 ms", "variables": ["energy"], "statistics": ["energy"]},
}
linear = nanorotor.simulate(base, progress=False)
elliptical = nanorotor.simulate(
    base,
    {"trap.ellipticity": 4 * math.pi / 32, "feedback.signal": "xi+eta"},
    progress=False,
)
linear

# %% [markdown]
# The energy ε = (E − I_z ω₃²/2 − U_min)/k_B, in kelvin, counts the two angles of the long axis
# and their two rates — four quadratic degrees of freedom — so a thermal ensemble starts at
# ⟨ε⟩ ≈ 2 T = 600 K (602.5 K with the anharmonic correction of the sin² potential).

# %%
fig, ax = plt.subplots(figsize=(7, 4))
plot.energy(linear, ax=ax, band="quantile", log=True, color="C0", label="linear, p_y")
plot.energy(elliptical, ax=ax, band="quantile", log=True, color="C1", label="θ = 4π/32, ξξ̇ + ηη̇")
ax.legend()
plt.show()

# %%
for name, ds in (("linear, p_y", linear), ("theta = 4 pi/32, xi+eta", elliptical)):
    e = ds["energy"]
    n = e.sizes["trajectory"]
    first, last = e.isel(time=0), e.isel(time=-1)
    sem0, sem1 = float(first.std(ddof=1)) / n**0.5, float(last.std(ddof=1)) / n**0.5
    print(
        f"{name:24s} <eps>(0) = {float(first.mean()):6.1f} ± {sem0:4.1f} K"
        f"   <eps>(80 ms) = {float(last.mean()):7.2f} ± {sem1:5.2f} K"
    )

# %% [markdown]
# The ± are standard errors of the mean. The spread of ε is as large as its mean, so with 300
# trajectories they are 20–25 K: the means agree with 602.5 K at the start and with the 300 K
# below to about two of them (the reproduction's 12,000 trajectories bring them to 3–4 K).
#
# Under linear cooling the small-angle theory conserves A₋² − A₊², so the surviving mode keeps
# a Boltzmann distribution of two degrees of freedom: ⟨ε⟩ → k_B T = 300 K (the paper: 312 K;
# 12,000 trajectories here give 306.6 ± 2.9 K, see the reproduction page). Elliptical light
# breaks that constant of motion and both modes cool, to ≈ 5 K after 80 ms. In the linear run
# the energies start with the Boltzmann law of four quadratic degrees of freedom,
# ε e^{−ε/T}/T², and end with that of two, e^{−ε/T}/T:

# %%
fig, ax = plt.subplots(figsize=(7, 4))
plot.histogram(linear, time=[0, -1], ax=ax, dof=[4, 2])
plt.show()
