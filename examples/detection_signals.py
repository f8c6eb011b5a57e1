"""Detector signals P45 and Px of a nanodumbbell versus orientation, next to p_y and p_z.

Usage: python examples/detection_signals.py [output.png]   (default detection_signals.png)

Left: alpha swept at beta = pi/2 (P45 vs p_y = n_x n_y); right: beta swept at alpha = 0
(Px vs p_z = n_x n_z). Particle at the Appendix-B axial offset z_d (radiation reaction on).
Signals are drawn in W (left axes); p_y, p_z scaled by the small-angle calibration slope
(dashed) so that the two curves coincide where the detection is linear.
"""

from __future__ import annotations

import math
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from nanorotor.detection import (  # noqa: E402
    axial_offset_force_balance,
    detector_signals,
    rayleigh_range,
    signal_calibration,
)
from nanorotor.particle import Dumbbell  # noqa: E402
from nanorotor.state import axis_from_angles, dipole_components  # noqa: E402
from nanorotor.trap import Trap  # noqa: E402


def main(path: str = "detection_signals.png", n: int = 361) -> str:
    particle = Dumbbell(radius=85e-9, density=2000.0, refractive_index=1.458)
    trap = Trap(wavelength=1550e-9, power=0.5, numerical_aperture=0.45)
    zd = axial_offset_force_balance(particle, trap)
    cal = signal_calibration(particle=particle, trap=trap, offset=zd)

    angle = np.linspace(-math.pi, math.pi, n)
    s_a = detector_signals(angle, np.full(n, math.pi / 2), particle=particle, trap=trap, offset=zd)
    py, _ = dipole_components(axis_from_angles(angle, np.full(n, math.pi / 2)))
    s_b = detector_signals(
        np.zeros(n), math.pi / 2 - angle, particle=particle, trap=trap, offset=zd
    )
    _, pz = dipole_components(axis_from_angles(np.zeros(n), math.pi / 2 - angle))

    fig, axes = plt.subplots(1, 2, figsize=(11, 4.2), constrained_layout=True)
    ax = axes[0]
    ax.plot(angle, s_a["p45"] * 1e6, label="$P_{45}$ total")
    ax.plot(angle, s_a["p45_homodyne"] * 1e6, ":", label="homodyne part")
    ax.plot(angle, cal["p45_per_py"] * py * 1e6, "--", label=r"slope $\times\, p_y$")
    ax.set_xlabel(r"$\alpha$ (rad), $\beta=\pi/2$")
    ax.set_ylabel(r"$P_{45}$ ($\mu$W)")
    ax.set_title(r"45$^\circ$ PBS vs $p_y = n_x n_y$")
    ax.legend(fontsize=8)
    ax = axes[1]
    ax.plot(angle, s_b["px"] * 1e6, label="$P_x$ total")
    ax.plot(angle, s_b["px_homodyne"] * 1e6, ":", label="homodyne part")
    ax.plot(angle, cal["px_per_pz"] * pz * 1e6, "--", label=r"slope $\times\, p_z$")
    ax.set_xlabel(r"$\eta = \pi/2 - \beta$ (rad), $\alpha=0$")
    ax.set_ylabel(r"$P_x$ ($\mu$W)")
    ax.set_title(r"split detection vs $p_z = n_x n_z$")
    ax.legend(fontsize=8)
    fig.suptitle(
        f"R = 85 nm dumbbell, 1550 nm, 0.5 W, NA 0.45, $z_d/z_R$ = {zd / rayleigh_range(trap):.3f}",
        fontsize=10,
    )
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


if __name__ == "__main__":
    print(main(sys.argv[1] if len(sys.argv) > 1 else "detection_signals.png"))
