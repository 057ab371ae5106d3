-- `calibra history`: every recorded run of one dataset, oldest first, with each metric's mean and
-- interval and whether its definition changed since the run before (a jump then is not drift).
-- `runs` is audit_runs, or a table of it read once.
SELECT r.run_id, r.started_at, m.metric, m.mean, m.ci_low, m.ci_high, m.macro_key,
       coalesce(lag(m.macro_key) OVER (PARTITION BY m.metric ORDER BY r.started_at, r.run_id) <> m.macro_key,
                false) AS redefined
FROM {{ runs }} r
JOIN metric_history m USING (run_id, dataset)
WHERE r.dataset = $dataset
  AND ($project IS NULL OR r.project = $project)
  AND r.started_at >= $since
  AND ($metric IS NULL OR m.metric = $metric)
ORDER BY m.metric, r.started_at, r.run_id;
