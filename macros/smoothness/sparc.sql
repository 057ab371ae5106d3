-- name: sparc
-- version: 1
-- analyzer: smoothness
-- grain: episode
-- unit: dimensionless arc length
-- better: higher
-- needs: trajectories(timestamps, actions, states, fps, jerk_sigma, gripper_dims, action_low, action_high, state_low, state_high)
-- description: Spectral arc length of the action speed profile (padding 4, cut-off 10 Hz or Nyquist, amplitude threshold 0.05). Negative; nearer zero is smoother.
-- citation: Balasubramanian, Melendez-Calderon & Burdet 2012, IEEE TBME 59(8); check value -1.41403 (siva82kb/smoothness)
-- negligible: 0.1
-- usage: sparc(...) over the trajectories view (calibra.metrics.udfs)
CREATE OR REPLACE MACRO sparc(timestamps, actions, states, fps, jerk_sigma, gripper_dims, action_low, action_high, state_low, state_high) AS
    (calibra_trajectory_metrics(timestamps, actions, states, fps, jerk_sigma, gripper_dims, action_low, action_high, state_low, state_high)).sparc;
    -- irregular timestamps are summarised by their median rate
