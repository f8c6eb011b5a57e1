"""Integrators: how time advances.

* ``compositions``: splitting methods as data (:class:`~.compositions.Composition`);
* ``flows``: the exact drift and kick sub-flows; ``noise_step``: gas and shot noise;
* ``kernel``: the compiled loop over ensembles, one parameter record; ``rng``: its generator;
* ``step_rule``: the default step from the feedback depth;
* ``fast``: the fast route over a System; ``reference`` / ``reference_sde``: scipy and
  stochastic-RK4 routes, the yardsticks; the general body's ``fast_rigid`` (kernel
  ``rigid_kernel``) and its yardsticks ``reference_rigid`` (DOP853) / ``reference_rigid_sde``
  (stochastic RK4, with noise);
* ``samples``: compiled per-sample observables; ``compile_target``: the numba CPU setting.

Importing this package imports no numba; the kernel modules do (see ``compile_target``).
"""
