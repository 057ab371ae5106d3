-- name: jerk_spike_rate
-- version: 1
-- analyzer: smoothness
-- grain: episode
-- unit: fraction of frames
-- better: lower
-- needs: frames(timestamp, action, frame_index, jerk_sigma)
-- description: Fraction of frames whose action jerk magnitude exceeds median + sigma * 1.4826 * MAD of the episode's jerk magnitudes (sigma = 5, --sigma-limit).
-- citation: robust outlier rule, median +/- k*1.4826*MAD (Leys et al. 2013, J Exp Soc Psychol 49:764)
-- negligible: 0.005
-- usage: jerk_spike_rate(timestamp, action, frame_index, jerk_sigma)
CREATE OR REPLACE MACRO jerk_spike_rate(timestamp, action, frame_index, jerk_sigma) AS
    calibra_jerk_spike_rate(list(timestamp ORDER BY frame_index), list(action ORDER BY frame_index), any_value(jerk_sigma));  -- numpy: calibra.metrics.compute_jerk_spike_rate
