-- Each metric of a dataset and of what a transform made of it (attached as `after`): both means,
-- the source's 95% interval, and where the new mean falls against that interval: within it,
-- outside it by less than the metric's negligible difference, beyond it on the better side, or on
-- the worse side (either side is 'outside' where neither is better). NULL where a mean is undefined.
SELECT b.metric, mc.analyzer, mc.better, b.mean AS before, b.ci_low, b.ci_high, a.mean AS after,
       CASE WHEN b.mean IS NULL OR a.mean IS NULL THEN NULL
            WHEN a.mean BETWEEN b.ci_low AND b.ci_high THEN 'within'
            WHEN a.mean BETWEEN b.ci_low - mc.negligible AND b.ci_high + mc.negligible THEN 'negligible'
            WHEN mc.better = 'none' THEN 'outside'
            WHEN (mc.better = 'lower') = (a.mean < b.ci_low) THEN 'better'
            ELSE 'worse' END AS against_interval
FROM dataset_metrics b
JOIN after.dataset_metrics a USING (metric)
JOIN metrics_catalog mc ON mc.name = b.metric
ORDER BY list_position(['integrity', 'temporal', 'smoothness', 'coverage', 'task_structure'], mc.analyzer),
         b.metric;
