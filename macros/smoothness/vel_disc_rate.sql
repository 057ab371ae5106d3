-- name: vel_disc_rate
-- version: 1
-- analyzer: smoothness
-- grain: episode
-- unit: fraction of moving frames
-- better: lower
-- needs: trajectories(timestamps, actions, states, fps, jerk_sigma, gripper_dims, action_low, action_high, state_low, state_high)
-- description: Fraction of moving frames where the action velocity jumps by more than half the sum of the neighbouring speeds; frames under 5% of the p95 speed do not count.
-- citation: velocity discontinuity as in trajectory segmentation (Flash & Hogan 1985 minimum-jerk model: velocity is continuous)
-- negligible: 0.01
-- usage: vel_disc_rate(...) over the trajectories view (calibra.metrics.udfs)
CREATE OR REPLACE MACRO vel_disc_rate(timestamps, actions, states, fps, jerk_sigma, gripper_dims, action_low, action_high, state_low, state_high) AS
    (calibra_trajectory_metrics(timestamps, actions, states, fps, jerk_sigma, gripper_dims, action_low, action_high, state_low, state_high)).vel_disc_rate;
    -- numpy: calibra.metrics.compute_velocity_discontinuity_rate
