-- Each metric's dataset mean and bootstrap interval, with what the catalog says of it.
SELECT dm.metric, mc.analyzer, mc.unit, mc.better, dm.mean, dm.ci_low, dm.ci_high,
       dm.n_episodes, dm.version, mc.description
FROM dataset_metrics dm
JOIN metrics_catalog mc ON mc.name = dm.metric
ORDER BY list_position(['integrity', 'temporal', 'smoothness', 'coverage', 'task_structure'], mc.analyzer),
         dm.metric;
