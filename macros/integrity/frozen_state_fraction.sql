-- name: frozen_state_fraction
-- version: 1
-- analyzer: integrity
-- grain: episode
-- unit: fraction of moving frames
-- better: lower
-- needs: trajectories(timestamps, actions, states, fps, jerk_sigma, gripper_dims, action_low, action_high, state_low, state_high)
-- description: Fraction of frames where the action moves but the whole state vector repeats the previous frame exactly.
-- citation: stale-sensor detection (repeated samples while commanded), cf. Kalman-filter innovation checks
-- negligible: 0.02
-- usage: frozen_state_fraction(...) over the trajectories view (calibra.metrics.udfs)
CREATE OR REPLACE MACRO frozen_state_fraction(timestamps, actions, states, fps, jerk_sigma, gripper_dims, action_low, action_high, state_low, state_high) AS
    (calibra_trajectory_metrics(timestamps, actions, states, fps, jerk_sigma, gripper_dims, action_low, action_high, state_low, state_high)).frozen_state_fraction;
    -- numpy: calibra.metrics.compute_frozen_state_fraction
