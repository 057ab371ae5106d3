-- name: nan_count
-- version: 1
-- analyzer: integrity
-- grain: episode
-- unit: count of values
-- better: lower
-- needs: step_intervals(action, state)
-- description: Number of NaN or infinite values in the episode's action and state vectors.
-- citation: IEEE 754 non-finite values; LeRobot training fails on NaN in normalisation stats
-- usage: nan_count(action, state)
CREATE OR REPLACE MACRO nan_count(action, state) AS
    sum(len(list_filter(action, lambda v: NOT isfinite(v)))
        + coalesce(len(list_filter(state, lambda v: NOT isfinite(v))), 0));  -- non-finite values in both vectors, every frame
