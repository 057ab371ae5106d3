-- name: action_obs_lag
-- version: 1
-- analyzer: temporal
-- grain: episode
-- unit: frames
-- better: lower
-- needs: trajectories(timestamps, actions, states, fps, jerk_sigma, gripper_dims, action_low, action_high, state_low, state_high)
-- description: Frames of lag (0 to 1 s) maximising the cross-correlation of action velocity and state velocity, summed over dimensions. NULL when action and state widths differ.
-- citation: time-delay estimation by cross-correlation (Knapp & Carter 1976)
-- negligible: 1
-- usage: action_obs_lag(...) over the trajectories view (calibra.metrics.udfs)
CREATE OR REPLACE MACRO action_obs_lag(timestamps, actions, states, fps, jerk_sigma, gripper_dims, action_low, action_high, state_low, state_high) AS
    (calibra_trajectory_metrics(timestamps, actions, states, fps, jerk_sigma, gripper_dims, action_low, action_high, state_low, state_high)).action_obs_lag;
    -- numpy: calibra.metrics.compute_action_obs_lag
