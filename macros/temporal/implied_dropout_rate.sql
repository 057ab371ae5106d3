-- name: implied_dropout_rate
-- version: 1
-- analyzer: temporal
-- grain: episode
-- unit: fraction of frames
-- better: lower
-- needs: frames(action, frame_index)
-- description: Dropped frames read from the motion: moving intervals whose displacement is within 25% of k>=2 times its neighbours' mean imply k-1 missing frames; missing / (frames + missing).
-- citation: frame-drop detection from motion discontinuity; for datasets whose timestamps are synthetic (frame_index / fps)
-- negligible: 0.005
-- usage: implied_dropout_rate(action, frame_index)
CREATE OR REPLACE MACRO implied_dropout_rate(action, frame_index) AS
    calibra_implied_dropout_rate(list(action ORDER BY frame_index));  -- numpy: calibra.metrics.compute_implied_dropout_rate
