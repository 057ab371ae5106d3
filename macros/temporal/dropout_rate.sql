-- name: dropout_rate
-- version: 1
-- analyzer: temporal
-- grain: episode
-- unit: fraction of frames
-- better: lower
-- needs: step_intervals(dt, period)
-- description: Estimated missing frames / (frames + missing), missing = sum of max(0, round(dt / P) - 1), P = 1 / fps from metadata.
-- citation: frame-drop estimate from inter-frame gaps, as in video QoE monitoring (ITU-T P.1203 stalling model)
-- negligible: 0.005
-- usage: dropout_rate(dt, period)
CREATE OR REPLACE MACRO dropout_rate_missing(dt, period) AS
    sum(greatest(round(dt / period) - 1, 0));  -- frames the gaps imply were never written

CREATE OR REPLACE MACRO dropout_rate(dt, period) AS
    coalesce(dropout_rate_missing(dt, period), 0)
    / (count(period) + coalesce(dropout_rate_missing(dt, period), 0));  -- count(period): every frame
