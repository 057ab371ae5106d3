-- name: stuck_joint_fraction
-- version: 1
-- analyzer: integrity
-- grain: episode
-- unit: fraction of commanded frames
-- better: lower
-- needs: trajectories(timestamps, actions, states, fps, jerk_sigma, gripper_dims, action_low, action_high, state_low, state_high)
-- description: For the worst joint, the fraction of frames it is commanded to move (|da| >= 5% of its p95) while its state does not change at all. NULL when action and state widths differ.
-- citation: actuator fault detection by command/response mismatch (Isermann 2006, Fault-Diagnosis Systems)
-- negligible: 0.05
-- usage: stuck_joint_fraction(...) over the trajectories view (calibra.metrics.udfs)
CREATE OR REPLACE MACRO stuck_joint_fraction(timestamps, actions, states, fps, jerk_sigma, gripper_dims, action_low, action_high, state_low, state_high) AS
    (calibra_trajectory_metrics(timestamps, actions, states, fps, jerk_sigma, gripper_dims, action_low, action_high, state_low, state_high)).stuck_joint_fraction;
    -- numpy: calibra.metrics.compute_stuck_joint_fraction
