-- name: implied_dropout_rate
-- version: 1
-- analyzer: temporal
-- grain: episode
-- unit: fraction of frames
-- better: lower
-- needs: trajectories(timestamps, actions, states, fps, jerk_sigma, gripper_dims, action_low, action_high, state_low, state_high)
-- description: Dropped frames read from the motion: moving intervals whose displacement is within 25% of k>=2 times its neighbours' mean imply k-1 missing frames; missing / (frames + missing).
-- citation: frame-drop detection from motion discontinuity; for datasets whose timestamps are synthetic (frame_index / fps)
-- negligible: 0.005
-- usage: implied_dropout_rate(...) over the trajectories view (calibra.metrics.udfs)
CREATE OR REPLACE MACRO implied_dropout_rate(timestamps, actions, states, fps, jerk_sigma, gripper_dims, action_low, action_high, state_low, state_high) AS
    (calibra_trajectory_metrics(timestamps, actions, states, fps, jerk_sigma, gripper_dims, action_low, action_high, state_low, state_high)).implied_dropout_rate;
    -- numpy: calibra.metrics.compute_implied_dropout_rate
