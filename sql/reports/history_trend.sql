-- The HTML report's history: every recorded run (calibra run) of this dataset's source, oldest
-- first, with each metric's mean and whether its definition changed since the run before.
SELECT m.metric, r.run_id, r.started_at, m.mean,
       coalesce(lag(m.macro_key) OVER (PARTITION BY r.dataset, m.metric ORDER BY r.started_at, r.run_id)
                <> m.macro_key, false) AS redefined
FROM audit_runs r
JOIN metric_history m USING (run_id, dataset)
WHERE r.source = $source
ORDER BY m.metric, r.started_at, r.run_id;
