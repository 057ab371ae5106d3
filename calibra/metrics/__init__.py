"""Calibra's metric definitions as plain numpy functions on (T, D) arrays, for users without a
pipeline. The SQL macros in macros/ call exactly these (registered as DuckDB functions), so a
number from ``calibra audit`` and one from here agree.

    from calibra.metrics import compute_ldlj, velocity
    v, t = velocity(actions, timestamps)
    compute_ldlj(v, timestamps=t)
"""

from calibra.metrics.coverage import compute_action_entropy, compute_pca_top2_variance, compute_state_entropy
from calibra.metrics.integrity import (
    compute_clipping_fraction,
    compute_dim_static_fraction,
    compute_frozen_state_fraction,
    compute_nan_count,
    compute_stuck_joint_fraction,
    compute_zero_variance_dims,
)
from calibra.metrics.kinematics import speed, velocity
from calibra.metrics.smoothness import (
    compute_action_state_divergence,
    compute_contact_density,
    compute_jerk_spike_rate,
    compute_ldlj,
    compute_sparc,
    compute_velocity_discontinuity_rate,
)
from calibra.metrics.task_structure import compute_grasp_events
from calibra.metrics.temporal import (
    compute_action_obs_lag,
    compute_dropout_rate,
    compute_implied_dropout_rate,
    compute_jitter_cv,
    compute_static_fraction,
)

__all__ = [
    "compute_action_entropy", "compute_action_obs_lag", "compute_action_state_divergence",
    "compute_clipping_fraction", "compute_contact_density", "compute_dim_static_fraction", "compute_dropout_rate",
    "compute_frozen_state_fraction",
    "compute_grasp_events", "compute_implied_dropout_rate", "compute_jerk_spike_rate", "compute_jitter_cv",
    "compute_ldlj", "compute_nan_count", "compute_pca_top2_variance", "compute_sparc",
    "compute_state_entropy", "compute_static_fraction", "compute_stuck_joint_fraction",
    "compute_velocity_discontinuity_rate", "compute_zero_variance_dims", "speed", "velocity",
]
