-- name: jerk_spike_rate
-- version: 1
-- analyzer: smoothness
-- grain: episode
-- unit: fraction of frames
-- better: lower
-- needs: trajectories(timestamps, actions, states, fps, jerk_sigma, gripper_dims, action_low, action_high, state_low, state_high)
-- description: Fraction of frames whose action jerk magnitude exceeds median + sigma * 1.4826 * MAD of the episode's jerk magnitudes (sigma = 5, --sigma-limit).
-- citation: robust outlier rule, median +/- k*1.4826*MAD (Leys et al. 2013, J Exp Soc Psychol 49:764)
-- negligible: 0.005
-- usage: jerk_spike_rate(...) over the trajectories view (calibra.metrics.udfs)
CREATE OR REPLACE MACRO jerk_spike_rate(timestamps, actions, states, fps, jerk_sigma, gripper_dims, action_low, action_high, state_low, state_high) AS
    (calibra_trajectory_metrics(timestamps, actions, states, fps, jerk_sigma, gripper_dims, action_low, action_high, state_low, state_high)).jerk_spike_rate;
    -- numpy: calibra.metrics.compute_jerk_spike_rate
