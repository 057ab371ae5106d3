-- name: frozen_state_fraction
-- version: 1
-- analyzer: integrity
-- grain: episode
-- unit: fraction of moving frames
-- better: lower
-- needs: frames(action, state, frame_index)
-- description: Fraction of frames where the action moves but the whole state vector repeats the previous frame exactly.
-- citation: stale-sensor detection (repeated samples while commanded), cf. Kalman-filter innovation checks
-- negligible: 0.02
-- usage: frozen_state_fraction(action, state, frame_index)
CREATE OR REPLACE MACRO frozen_state_fraction(action, state, frame_index) AS
    calibra_frozen_state_fraction(list(action ORDER BY frame_index), list(state ORDER BY frame_index));  -- numpy: calibra.metrics.compute_frozen_state_fraction
