-- dataset_constants: one row of what dataset-relative metrics need — the declared rate, the
-- gripper dimensions (1-based), the jerk-spike threshold in MADs, and each action and state
-- dimension's range over the whole dataset (the histogram range of the entropies).
CREATE OR REPLACE TABLE dataset_constants AS
WITH action_dims AS (
    SELECT i, min(v)::DOUBLE AS lo, max(v)::DOUBLE AS hi
    FROM (SELECT unnest(action) AS v, generate_subscripts(action, 1) AS i FROM steps)
    WHERE isfinite(v)
    GROUP BY i
),
state_dims AS (
    SELECT i, min(v)::DOUBLE AS lo, max(v)::DOUBLE AS hi
    FROM (SELECT unnest(state) AS v, generate_subscripts(state, 1) AS i FROM steps)
    WHERE isfinite(v)
    GROUP BY i
)
SELECT
    1.0 / {{ period }} AS fps,
    {{ gripper_dims }}::INTEGER[] AS gripper_dims,
    {{ jerk_sigma }}::DOUBLE AS jerk_sigma,
    (SELECT list(lo ORDER BY i) FROM action_dims) AS action_low,
    (SELECT list(hi ORDER BY i) FROM action_dims) AS action_high,
    (SELECT list(lo ORDER BY i) FROM state_dims) AS state_low,
    (SELECT list(hi ORDER BY i) FROM state_dims) AS state_high;
