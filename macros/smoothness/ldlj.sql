-- name: ldlj
-- version: 1
-- analyzer: smoothness
-- grain: episode
-- unit: nats (log of a dimensionless ratio)
-- better: higher
-- needs: trajectories(timestamps, actions, states, fps, jerk_sigma, gripper_dims, action_low, action_high, state_low, state_high)
-- description: Log dimensionless jerk of the action velocity: -ln((T^3 / v_peak^2) * integral |d2v/dt2|^2 dt). Negative; nearer zero is smoother.
-- citation: Balasubramanian, Melendez-Calderon, Roby-Brami & Burdet 2015, J NeuroEng Rehabil 12:112; check value -5.81636 (siva82kb/smoothness)
-- negligible: 0.5
-- usage: ldlj(...) over the trajectories view (calibra.metrics.udfs)
CREATE OR REPLACE MACRO ldlj(timestamps, actions, states, fps, jerk_sigma, gripper_dims, action_low, action_high, state_low, state_high) AS
    (calibra_trajectory_metrics(timestamps, actions, states, fps, jerk_sigma, gripper_dims, action_low, action_high, state_low, state_high)).ldlj;
    -- velocities are finite differences over the measured frame intervals
