"""Detector signals P45 and Px of a nanodumbbell versus orientation, next to p_y and p_z.

Usage: python examples/detection_signals.py [output.png]   (default detection_signals.png)

Left: alpha swept at beta = pi/2 (P45 vs p_y = n_x n_y); right: beta swept at alpha = 0
(Px vs p_z = n_x n_z). Particle at the Appendix-B axial offset z_d (radiation reaction on).
Signals are drawn in W (left axes); p_y, p_z scaled by the small-angle calibration slope
(dashed) so that the two curves coincide where the detection is linear.
"""

from __future__ import annotations

import sys

from nanorotor.particle import Dumbbell
from nanorotor.plots import plot_detector_signals
from nanorotor.trap import Trap


def main(path: str = "detection_signals.png") -> str:
    particle = Dumbbell(radius=85e-9, density=2000.0, refractive_index=1.458)
    trap = Trap(wavelength=1550e-9, power=0.5, numerical_aperture=0.45)
    return str(plot_detector_signals(particle, trap, path))


if __name__ == "__main__":
    print(main(sys.argv[1] if len(sys.argv) > 1 else "detection_signals.png"))
