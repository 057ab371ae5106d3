-- name: clipping_fraction
-- version: 1
-- analyzer: integrity
-- grain: episode
-- unit: fraction of frames
-- better: lower
-- needs: trajectories(timestamps, actions, states, fps, jerk_sigma, gripper_dims, action_low, action_high, state_low, state_high)
-- description: Fraction of frames where a non-gripper action dimension sits at its episode extreme for 3 or more identical frames (saturation).
-- citation: signal clipping detection by flat runs at the extremes (e.g. audio clipping detectors)
-- negligible: 0.02
-- relative: dataset
-- usage: clipping_fraction(...) over the trajectories view (calibra.metrics.udfs)
CREATE OR REPLACE MACRO clipping_fraction(timestamps, actions, states, fps, jerk_sigma, gripper_dims, action_low, action_high, state_low, state_high) AS
    (calibra_trajectory_metrics(timestamps, actions, states, fps, jerk_sigma, gripper_dims, action_low, action_high, state_low, state_high)).clipping_fraction;
    -- gripper dimensions are excluded: they rest at their limits by design
