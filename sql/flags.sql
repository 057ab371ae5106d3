-- flags: what is wrong, in one table. Six sources (plus dimensions static across most episodes): landing findings (files, totals, lengths),
-- integrity counts that are wrong at any size (NaN values, frame index gaps), meta/stats.json
-- against the data, the dataset clock (timing view), near-duplicate episode pairs, and episodes
-- that stand out in a metric in the direction the metric calls worse (an outlier in the better
-- direction is not a flag).
-- A table, not a view, for the same reason as episode_scores: fixed until the next catalog build,
-- and 50 ms a query as a view.
CREATE OR REPLACE TABLE flags AS
SELECT 'landing' AS source, scope, episode_index, "check" AS metric, NULL::DOUBLE AS value,
       NULL::DOUBLE AS threshold, severity, message
FROM findings
UNION ALL
SELECT 'timing', 'dataset', NULL, 'fps_mismatch', measured_fps, declared_fps, 'warning',
       printf('the clock runs at %.2f Hz (median frame interval %.4f s) but the dataset declares %g fps',
              measured_fps, median_dt_s, declared_fps)
FROM timing
WHERE abs(measured_fps / declared_fps - 1) > 0.05  -- 5%: beyond any recorder's rounding
UNION ALL
SELECT 'timing', 'dataset', NULL, 'synthetic_timestamps', max_grid_offset_s, NULL, 'info',
       'timestamps are exactly frame_index / fps (as LeRobot''s recorder writes them, or as calibra places '
       || 'frames where the source stores no clock): jitter_cv and '
       || 'dropout_rate read zero by construction and say nothing about the real clock'
FROM timing
WHERE on_grid
UNION ALL
SELECT 'timing', 'dataset', NULL, 'non_increasing_timestamps', non_increasing_steps, 0, 'critical',
       printf('%d frames have a timestamp not after the previous frame''s (episodes %s)',
              non_increasing_steps, array_to_string(non_increasing_episodes[1:10], ', '))
FROM timing
WHERE non_increasing_steps > 0
UNION ALL
SELECT 'stats', 'dataset', NULL, 'stats_json', NULL, NULL, 'warning',
       printf('meta/stats.json disagrees with the data on %d %s dimension(s), e.g. dimension %d %s declared %.4g, data %.4g; recompute the stats before training',
              count(*), role, min(dim), arg_min(statistic, dim), arg_min(declared, dim), arg_min(measured, dim))
FROM stats_check
GROUP BY role
UNION ALL
SELECT 'pairs', 'episode', episode_b, 'near_duplicate', distance, threshold, 'warning',
       printf('near-duplicate of episode %d (signature RMS distance %.3g < %.3g)', episode_a, distance, threshold)
FROM near_duplicates
{% for metric, severity, message in [
    ("nan_count", "critical", "%d NaN or infinite values in action or state: normalisation and training break on them"),
    ("frame_index_gaps", "warning", "%d frame indices missing or repeated in the episode: lost rows or a broken boundary"),
] if metric in metrics %}UNION ALL
-- Integrity counts that are wrong at any size, however many episodes share them.
SELECT 'integrity', 'episode', episode_index, {{ metric | literal }}, {{ metric | ident }}, 0, {{ severity | literal }},
       printf({{ message | literal }}, {{ metric | ident }}::BIGINT)
FROM episode_metrics
WHERE {{ metric | ident }} > 0
{% endfor %}{% if 'action_dim_static' in metrics %}UNION ALL
-- A dimension commanded to one value on more than 80% of steps in more than 80% of the episodes.
SELECT 'integrity', 'dataset', NULL, 'static_dimension', n_static / n, 0.8, 'warning',
       printf('action dimension %d keeps its value on more than 80%% of steps in %d of %d episodes: an unused '
              || 'degree of freedom or a stuck actuator%s', dim - 1, n_static, n,
              CASE WHEN list_contains(c.gripper_dims, dim) THEN ' (it is a gripper: expected if it rarely moves)'
                   ELSE '' END)
FROM (
    SELECT d.dim, count(*) FILTER (WHERE f.action_dim_static[d.dim] > 0.8) AS n_static, count(*) AS n
    FROM episode_features f, (SELECT unnest(range(1, {{ action_dim }} + 1)) AS dim) d
    WHERE f.action_dim_static IS NOT NULL AND len(f.action_dim_static) >= d.dim
    GROUP BY d.dim
) s, dataset_constants c
WHERE n_static > 0.8 * n
{% endif %}UNION ALL
SELECT 'outlier', 'episode', episode_index, metric, value, 3.5, 'warning',
       printf('%s = %.4g is %s (modified z %.1f, dataset median %.4g)',
              metric, value, direction, modified_z, median)
FROM outliers
WHERE is_worse AND metric NOT IN ('nan_count', 'frame_index_gaps');  -- flagged above at any size
