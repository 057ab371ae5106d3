-- name: static_fraction
-- version: 1
-- analyzer: temporal
-- grain: episode
-- unit: fraction of frames
-- better: lower
-- needs: frames(timestamp, action, frame_index)
-- description: Fraction of frames slower than 5% of the episode's 95th-percentile action speed (the operator idling).
-- citation: idle-segment detection by a speed threshold relative to peak speed (e.g. movement onset at 5% of peak velocity)
-- negligible: 0.05
-- usage: static_fraction(timestamp, action, frame_index)
CREATE OR REPLACE MACRO static_fraction(timestamp, action, frame_index) AS
    calibra_static_fraction(list(timestamp ORDER BY frame_index), list(action ORDER BY frame_index));  -- numpy: calibra.metrics.compute_static_fraction
