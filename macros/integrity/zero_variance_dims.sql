-- name: zero_variance_dims
-- version: 1
-- analyzer: integrity
-- grain: episode
-- unit: dimensions
-- better: lower
-- needs: frames(action, frame_index)
-- description: Number of action dimensions that never change during the episode (dead or unused joints).
-- citation: constant-feature check, e.g. scikit-learn VarianceThreshold(0)
-- negligible: 0.5
-- usage: zero_variance_dims(action, frame_index)
CREATE OR REPLACE MACRO zero_variance_dims(action, frame_index) AS
    calibra_zero_variance_dims(list(action ORDER BY frame_index));  -- numpy: calibra.metrics.compute_zero_variance_dims
