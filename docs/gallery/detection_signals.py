# %% [markdown]
# # Detector signals
#
# What a lab measures instead of p_y and p_z: the light scattered by the dumbbell interferes with
# the trapping beam, and two detectors behind the collection lens turn the orientation into
# powers (paper Sec. III and Appendix B; *Detection*):
#
# * P45, the difference of the two ports of a polarising beam splitter at 45°, follows
#   p_y = n_x n_y;
# * Px, a split detector's difference along x, follows p_z = n_x n_z.
#
# The particle sits at its axial offset z_d (Appendix B: where the scattering force balances the
# gradient force), and its dipole includes the radiation-reaction correction to the
# polarizability (`detector_signals`' default). Below, each signal against the angle that drives
# it, next to the dipole component scaled by the small-angle calibration slope: the curves
# coincide where the detection is linear.

# %%
# %matplotlib inline
import math

import matplotlib.pyplot as plt
import numpy as np

from nanorotor.detection import (
    axial_offset_force_balance,
    detector_signals,
    rayleigh_range,
    signal_calibration,
)
from nanorotor.particle import Dumbbell
from nanorotor.state import axis_from_angles, dipole_components
from nanorotor.trap import Trap

particle = Dumbbell(radius=85e-9, density=2000.0, refractive_index=1.458)
trap = Trap(wavelength=1550e-9, power=0.5, numerical_aperture=0.45)
zd = axial_offset_force_balance(particle, trap)
cal = signal_calibration(particle=particle, trap=trap, offset=zd)
print(f"axial offset z_d = {zd * 1e9:.1f} nm = {zd / rayleigh_range(trap):.4f} z_R")
print(f"slope dP45/dp_y = {cal['p45_per_py'] * 1e6:.3f} uW")
print(f"slope dPx/dp_z = {cal['px_per_pz'] * 1e6:.3f} uW")

# %%
angle = np.linspace(-math.pi, math.pi, 361)
half = np.full_like(angle, math.pi / 2)
# alpha swept in the focal plane (beta = pi/2) drives p_y; beta swept at alpha = 0 drives p_z
s_a = detector_signals(angle, half, particle=particle, trap=trap, offset=zd)
p_y, _ = dipole_components(axis_from_angles(angle, half))
s_b = detector_signals(np.zeros_like(angle), half - angle, particle=particle, trap=trap, offset=zd)
_, p_z = dipole_components(axis_from_angles(np.zeros_like(angle), half - angle))

fig, axes = plt.subplots(1, 2, figsize=(11, 4.2), constrained_layout=True)
panels = (
    (axes[0], s_a, "p45", p_y, cal["p45_per_py"], "α (rad), β = π/2", "P₄₅", "p_y"),
    (axes[1], s_b, "px", p_z, cal["px_per_pz"], "η = π/2 − β (rad), α = 0", "P_x", "p_z"),
)
for ax, sig, key, dipole, slope, xlabel, name, qname in panels:
    ax.plot(angle, sig[key] * 1e6, label=f"{name} total")
    ax.plot(angle, sig[f"{key}_homodyne"] * 1e6, ":", label="homodyne part")
    ax.plot(angle, slope * dipole * 1e6, "--", label=f"slope × {qname}")
    ax.set(xlabel=xlabel, ylabel=f"{name} (µW)", title=f"{name} against {qname}")
    ax.legend(fontsize=8)
plt.show()

# %% [markdown]
# Both signals follow their dipole component over the whole turn, not only near equilibrium:
# P45 is linear in p_y = n_x n_y (not in the angle), to better than 1 % even at 80°. The
# homodyne part, 2 Re E_inc*·E_sc, carries about 94 % of P45 (90 % of Px); the scattered power
# |E_sc|² adds the rest with nearly the same angular form. This is what lets the computed
# signals close the feedback loop in place of p_y and p_z (`[feedback] detector = "pbs45"` or
# `"split"`). The deviation from the linear law at a few angles:

# %%
for deg in (1, 5, 20, 45, 80):
    a = math.radians(deg)
    s = detector_signals(
        np.array([a]), np.array([math.pi / 2]), particle=particle, trap=trap, offset=zd
    )
    py, _ = dipole_components(axis_from_angles(np.array([a]), np.array([math.pi / 2])))
    linear = cal["p45_0"] + cal["p45_per_py"] * py[0]
    print(
        f"alpha = {deg:2d} deg: P45 = {s['p45'][0] * 1e6:7.4f} uW, linear {linear * 1e6:7.4f} uW,"
        f" {(s['p45'][0] / linear - 1) * 100:+.3f} %"
    )
