-- name: median_dt_s
-- version: 1
-- analyzer: temporal
-- grain: episode
-- unit: seconds
-- better: none
-- needs: step_intervals(dt)
-- description: Median frame interval; 1 / median_dt_s is the rate the episode was really recorded at.
-- citation: robust rate estimate (the median is unmoved by a minority of dropped or late frames)
-- negligible: 0.0005
-- usage: median_dt_s(dt)
CREATE OR REPLACE MACRO median_dt_s(dt) AS
    median(dt);  -- NULL on an episode's first frame is ignored
