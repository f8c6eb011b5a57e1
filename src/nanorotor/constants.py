"""Physical constants (SI units), exactly the floats ``scipy.constants`` gives (CODATA 2022).

Importing ``scipy.constants`` costs 0.1-0.2 s (it loads scipy's array-API layer), most of
``nanorotor info``'s budget; the modules take their constants from here instead, imported as
``from nanorotor import constants as sc`` so that ``sc.k`` reads as before. ``c``, ``h``,
``k`` are exact in the SI; ``hbar`` is scipy's value of h / (2 pi); ``epsilon_0``, ``mu_0`` and
``atomic_mass`` are measured (CODATA 2022). tests/test_constants.py checks each against
``scipy.constants`` bitwise, so a scipy with newer CODATA values fails there, not silently.
"""

from __future__ import annotations

__all__ = ["c", "h", "hbar", "k", "epsilon_0", "mu_0", "atomic_mass", "atm", "torr"]

#: speed of light in vacuum (m/s), exact
c = 299792458.0
#: Planck constant (J s), exact
h = 6.62607015e-34
#: reduced Planck constant h / (2 pi) (J s), as scipy.constants.hbar
hbar = 1.0545718176461565e-34
#: Boltzmann constant (J/K), exact
k = 1.380649e-23
#: vacuum electric permittivity (F/m), CODATA 2022
epsilon_0 = 8.8541878188e-12
#: vacuum magnetic permeability (N/A^2), CODATA 2022
mu_0 = 1.25663706127e-06
#: atomic mass constant (kg), CODATA 2022
atomic_mass = 1.66053906892e-27
#: standard atmosphere (Pa), exact
atm = 101325.0
#: torr = atm / 760 (Pa), as scipy.constants.torr
torr = atm / 760
