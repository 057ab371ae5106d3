-- name: zero_variance_dims
-- version: 1
-- analyzer: integrity
-- grain: episode
-- unit: dimensions
-- better: lower
-- needs: trajectories(timestamps, actions, states, fps, jerk_sigma, gripper_dims, action_low, action_high, state_low, state_high)
-- description: Number of action dimensions that never change during the episode (dead or unused joints).
-- citation: constant-feature check, e.g. scikit-learn VarianceThreshold(0)
-- negligible: 0.5
-- usage: zero_variance_dims(...) over the trajectories view (calibra.metrics.udfs)
CREATE OR REPLACE MACRO zero_variance_dims(timestamps, actions, states, fps, jerk_sigma, gripper_dims, action_low, action_high, state_low, state_high) AS
    (calibra_trajectory_metrics(timestamps, actions, states, fps, jerk_sigma, gripper_dims, action_low, action_high, state_low, state_high)).zero_variance_dims;
    -- numpy: calibra.metrics.compute_zero_variance_dims
