-- certify: each applicable rule of certify_rules (registered from certify_rules.csv) with the
-- dataset's value of its statistic — mean, 90th percentile or max of a metric over episodes, or a
-- dataset-level fraction — its outcome (fail / warn / pass / unmeasured) and the worst episodes.
WITH long AS (
    UNPIVOT (
        SELECT episode_index{% for m in metric_columns %}, {{ m | ident }}::DOUBLE AS {{ m | ident }}{% endfor %},
               (n_frames < $chunk)::INT::DOUBLE AS short_for_policy
        FROM episode_metrics
    ) ON COLUMNS(* EXCLUDE (episode_index)) INTO NAME metric VALUE value
),
per_metric AS (
    SELECT metric, avg(value) AS mean, quantile_cont(value, 0.9) AS p90, max(value) AS max,
           list(episode_index ORDER BY value DESC, episode_index) FILTER (WHERE value > 0) AS ranked
    FROM long
    WHERE isfinite(value)
    GROUP BY metric
),
measured AS (
    SELECT metric, 'mean' AS statistic, mean AS value, ranked FROM per_metric
    UNION ALL SELECT metric, 'p90', p90, ranked FROM per_metric
    UNION ALL SELECT metric, 'max', max, ranked FROM per_metric
    UNION ALL SELECT 'near_duplicate_fraction', 'dataset', near_duplicate_fraction,
                     (SELECT list(DISTINCT episode_b ORDER BY episode_b) FROM near_duplicates) FROM dataset_level
    UNION ALL SELECT 'short_episode_fraction', 'dataset', short_episode_fraction, NULL FROM dataset_level
    UNION ALL SELECT 'failed_demo_fraction', 'dataset', failed_demo_fraction,
                     (SELECT list(episode_index ORDER BY episode_index) FROM episodes WHERE NOT success)
              FROM dataset_level
    UNION ALL SELECT 'short_for_policy_fraction', 'dataset', mean, ranked FROM per_metric
              WHERE metric = 'short_for_policy'
)
SELECT r.rule, r.metric, r.statistic, r.control_mode, r.policy, r.direction, r.warn, r.fail, r.remediation,
       m.value,
       CASE
           WHEN m.value IS NULL THEN 'unmeasured'
           WHEN r.direction = 'above' AND m.value > r.fail THEN 'fail'
           WHEN r.direction = 'below' AND m.value < r.fail THEN 'fail'
           WHEN r.direction = 'above' AND m.value > r.warn THEN 'warn'
           WHEN r.direction = 'below' AND m.value < r.warn THEN 'warn'
           ELSE 'pass'
       END AS outcome,
       coalesce(m.ranked, [])[1:5] AS worst_episodes
FROM certify_rules r
LEFT JOIN measured m USING (metric, statistic)
WHERE r.control_mode IN ('any', $control_mode)
  AND r.policy IN ('any', $policy)
ORDER BY r.rule;
