-- Each metric's dataset mean with the direction that is better and its negligible difference.
SELECT dm.metric, dm.mean, mc.better, mc.negligible
FROM dataset_metrics dm
JOIN metrics_catalog mc ON mc.name = dm.metric;
