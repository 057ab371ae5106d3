-- Each scalar metric's dataset mean and bootstrap interval with its spread over episodes
-- (10th, 50th and 90th percentiles): what a reference profile keeps of a dataset.
WITH long AS (
    UNPIVOT (
        SELECT episode_index{% for m in metric_columns %}, {{ m | ident }}::DOUBLE AS {{ m | ident }}{% endfor %}
        FROM episode_metrics
    ) ON COLUMNS(* EXCLUDE (episode_index)) INTO NAME metric VALUE value
),
spread AS (
    SELECT metric,
           quantile_cont(value, 0.1) AS p10,
           quantile_cont(value, 0.5) AS p50,
           quantile_cont(value, 0.9) AS p90
    FROM long
    WHERE isfinite(value)
    GROUP BY metric
)
SELECT dm.metric, mc.analyzer, mc.unit, mc.better, mc.negligible, dm.mean, dm.ci_low, dm.ci_high, dm.n_episodes,
       dm.version, s.p10, s.p50, s.p90
FROM dataset_metrics dm
JOIN metrics_catalog mc ON mc.name = dm.metric
LEFT JOIN spread s ON s.metric = dm.metric
ORDER BY dm.metric;
