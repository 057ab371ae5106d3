-- name: static_fraction
-- version: 1
-- analyzer: temporal
-- grain: episode
-- unit: fraction of frames
-- better: lower
-- needs: trajectories(timestamps, actions, states, fps, jerk_sigma, gripper_dims, action_low, action_high, state_low, state_high)
-- description: Fraction of frames slower than 5% of the episode's 95th-percentile action speed (the operator idling).
-- citation: idle-segment detection by a speed threshold relative to peak speed (e.g. movement onset at 5% of peak velocity)
-- negligible: 0.05
-- usage: static_fraction(...) over the trajectories view (calibra.metrics.udfs)
CREATE OR REPLACE MACRO static_fraction(timestamps, actions, states, fps, jerk_sigma, gripper_dims, action_low, action_high, state_low, state_high) AS
    (calibra_trajectory_metrics(timestamps, actions, states, fps, jerk_sigma, gripper_dims, action_low, action_high, state_low, state_high)).static_fraction;
    -- numpy: calibra.metrics.compute_static_fraction
