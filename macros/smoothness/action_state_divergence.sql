-- name: action_state_divergence
-- version: 1
-- analyzer: smoothness
-- grain: episode
-- unit: ratio (dimensionless)
-- better: lower
-- needs: frames(action, state, frame_index)
-- description: Mean |a - s| over mean |s - mean(s)|: how far the state strays from the command relative to how far it moves. NULL when widths differ.
-- citation: tracking error normalised by motion amplitude (normalised RMS tracking error, control engineering)
-- negligible: 0.05
-- usage: action_state_divergence(action, state, frame_index)
CREATE OR REPLACE MACRO action_state_divergence(action, state, frame_index) AS
    calibra_action_state_divergence(list(action ORDER BY frame_index), list(state ORDER BY frame_index));  -- numpy: calibra.metrics.compute_action_state_divergence
