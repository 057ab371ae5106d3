-- name: action_state_divergence
-- version: 1
-- analyzer: smoothness
-- grain: episode
-- unit: ratio (dimensionless)
-- better: lower
-- needs: trajectories(timestamps, actions, states, fps, jerk_sigma, gripper_dims, action_low, action_high, state_low, state_high)
-- description: Mean |a - s| over mean |s - mean(s)|: how far the state strays from the command relative to how far it moves. NULL when widths differ.
-- citation: tracking error normalised by motion amplitude (normalised RMS tracking error, control engineering)
-- negligible: 0.05
-- usage: action_state_divergence(...) over the trajectories view (calibra.metrics.udfs)
CREATE OR REPLACE MACRO action_state_divergence(timestamps, actions, states, fps, jerk_sigma, gripper_dims, action_low, action_high, state_low, state_high) AS
    (calibra_trajectory_metrics(timestamps, actions, states, fps, jerk_sigma, gripper_dims, action_low, action_high, state_low, state_high)).action_state_divergence;
    -- numpy: calibra.metrics.compute_action_state_divergence
