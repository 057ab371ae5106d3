-- The latest recorded run of one dataset of a project, for the change checks.
SELECT *
FROM audit_runs
WHERE project = $project AND dataset = $dataset
ORDER BY started_at DESC, run_id DESC
LIMIT 1;
