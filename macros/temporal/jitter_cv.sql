-- name: jitter_cv
-- version: 1
-- analyzer: temporal
-- grain: episode
-- unit: ratio (dimensionless)
-- better: lower
-- needs: step_intervals(dt)
-- description: Coefficient of variation of the frame intervals: sample std / mean of dt.
-- citation: timing-jitter coefficient of variation, e.g. IEEE Std 2414-2020 (jitter as std of period)
-- negligible: 0.01
-- usage: jitter_cv(dt) -- dt is NULL on an episode's first frame and ignored
CREATE OR REPLACE MACRO jitter_cv(dt) AS
    stddev_samp(dt) / nullif(avg(dt), 0);  -- NULL for episodes of fewer than three frames
