-- name: stuck_joint_fraction
-- version: 1
-- analyzer: integrity
-- grain: episode
-- unit: fraction of commanded frames
-- better: lower
-- needs: trajectories(timestamps, actions, states, fps, jerk_sigma, gripper_dims, action_low, action_high, state_low, state_high)
-- description: For the worst joint, the share of its commanded frames (|da| >= 5% of its p95) that fall in its longest run of an unchanging state: one long run is a joint that stopped responding. NULL when action and state widths differ.
-- citation: actuator fault detection by command/response mismatch (Isermann 2006, Fault-Diagnosis Systems)
-- negligible: 0.05
-- usage: stuck_joint_fraction(...) over the trajectories view (calibra.metrics.udfs)
CREATE OR REPLACE MACRO stuck_joint_fraction(timestamps, actions, states, fps, jerk_sigma, gripper_dims, action_low, action_high, state_low, state_high) AS
    (calibra_trajectory_metrics(timestamps, actions, states, fps, jerk_sigma, gripper_dims, action_low, action_high, state_low, state_high)).stuck_joint_fraction;
    -- numpy: calibra.metrics.compute_stuck_joint_fraction
