-- name: action_obs_lag
-- version: 1
-- analyzer: temporal
-- grain: episode
-- unit: frames
-- better: lower
-- needs: frames(action, state, frame_index, fps)
-- description: Frames of lag (0 to 1 s) maximising the cross-correlation of action velocity and state velocity, over the dimensions both share.
-- citation: time-delay estimation by cross-correlation (Knapp & Carter 1976)
-- negligible: 1
-- usage: action_obs_lag(action, state, frame_index, fps)
CREATE OR REPLACE MACRO action_obs_lag(action, state, frame_index, fps) AS
    calibra_action_obs_lag(list(action ORDER BY frame_index), list(state ORDER BY frame_index), any_value(fps));  -- numpy: calibra.metrics.compute_action_obs_lag
