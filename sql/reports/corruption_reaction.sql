-- Each metric before and after corruption: the change, and whether it moved in the metric's worse
-- direction (either way where neither is better) by more than the original's 95% interval width
-- (or, for a metric whose interval is a point, its negligible difference); NULL where the metric
-- is undefined on either side.
SELECT o.metric, mc.analyzer, o.mean AS original, c.mean AS corrupted, c.mean - o.mean AS delta,
       o.ci_high - o.ci_low AS interval_width,
       CASE WHEN o.mean IS NULL OR c.mean IS NULL THEN NULL  -- undefined before or after: no verdict
            ELSE (CASE mc.better WHEN 'lower' THEN c.mean - o.mean
                                 WHEN 'higher' THEN o.mean - c.mean
                                 ELSE abs(c.mean - o.mean) END)
                 > greatest(o.ci_high - o.ci_low, mc.negligible) END AS reacted
FROM dataset_metrics o
JOIN corrupted.dataset_metrics c USING (metric)
JOIN metrics_catalog mc ON mc.name = o.metric
ORDER BY list_position(['integrity', 'temporal', 'smoothness', 'coverage', 'task_structure'], mc.analyzer),
         o.metric;
