-- dataset_constants: one row of what dataset-relative metrics need — the declared rate, the
-- gripper dimensions (1-based), the jerk-spike threshold in MADs, and each action and state
-- dimension's range, mean and population std over the whole dataset (the histogram range of the
-- entropies, and what meta/stats.json is checked against).
CREATE OR REPLACE TABLE dataset_constants AS
WITH action_dims AS (
    SELECT i, min(v)::DOUBLE AS lo, max(v)::DOUBLE AS hi, avg(v)::DOUBLE AS mean, stddev_pop(v)::DOUBLE AS std
    FROM (SELECT unnest(action) AS v, generate_subscripts(action, 1) AS i FROM steps)
    WHERE isfinite(v)
    GROUP BY i
),
state_dims AS (
    SELECT i, min(v)::DOUBLE AS lo, max(v)::DOUBLE AS hi, avg(v)::DOUBLE AS mean, stddev_pop(v)::DOUBLE AS std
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
    (SELECT list(hi ORDER BY i) FROM state_dims) AS state_high,
    (SELECT list(mean ORDER BY i) FROM action_dims) AS action_mean,
    (SELECT list(std ORDER BY i) FROM action_dims) AS action_std,
    (SELECT list(mean ORDER BY i) FROM state_dims) AS state_mean,
    (SELECT list(std ORDER BY i) FROM state_dims) AS state_std;
