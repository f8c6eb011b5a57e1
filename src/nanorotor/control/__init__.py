"""Measurement and feedback of one libration mode (docs/feedback.md).

``linear``: the linear theory of a feedback-cooled mode -- the exact discretisation of the
sampled loop, the Kalman and band-pass estimators and the cold-damping and LQR laws in one
form, the closed loop's stationary covariance, occupation and optima. Pure numpy/scipy.
"""

from .linear import (
    CONTROL_COST_BRACKET,
    DAMPING_BRACKET,
    ESTIMATORS,
    Estimator,
    ModeModel,
    SteadyState,
    bandpass,
    cold_damping_gain,
    cold_damping_high_q,
    imprecision_at_efficiency,
    kalman,
    lqr_gain,
    occupation_minimum,
    optimal_control_cost,
    optimal_damping,
    steady_state,
    weak_measurement_limit,
)

__all__ = [
    "CONTROL_COST_BRACKET",
    "DAMPING_BRACKET",
    "ESTIMATORS",
    "Estimator",
    "ModeModel",
    "SteadyState",
    "bandpass",
    "cold_damping_gain",
    "cold_damping_high_q",
    "imprecision_at_efficiency",
    "kalman",
    "lqr_gain",
    "occupation_minimum",
    "optimal_control_cost",
    "optimal_damping",
    "steady_state",
    "weak_measurement_limit",
]
