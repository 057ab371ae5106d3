-- name: action_dim_static
-- version: 1
-- analyzer: integrity
-- grain: episode
-- table: episode_features
-- unit: fraction of steps, one per action dimension
-- better: lower
-- needs: trajectories(timestamps, actions, states, fps, jerk_sigma, gripper_dims, action_low, action_high, state_low, state_high)
-- description: Per action dimension, the share of frame-to-frame steps on which the commanded value does not change; a dimension near 1 in most episodes is an unused degree of freedom or a stuck actuator.
-- citation: stuck-at fault detection by run length of unchanged samples (e.g. sensor validation, Yung & Clarke 1989)
-- usage: action_dim_static(...) over the trajectories view (calibra.metrics.udfs)
CREATE OR REPLACE MACRO action_dim_static(timestamps, actions, states, fps, jerk_sigma, gripper_dims, action_low, action_high, state_low, state_high) AS
    (calibra_trajectory_metrics(timestamps, actions, states, fps, jerk_sigma, gripper_dims, action_low, action_high, state_low, state_high)).action_dim_static;
    -- DOUBLE[], one share per action dimension
