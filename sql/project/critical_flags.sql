-- The dataset's critical flags as stable keys (source:metric:episode), for the new_critical_flags
-- change check, with their messages.
SELECT source || ':' || metric || ':' || coalesce(episode_index::VARCHAR, '-') AS key, message
FROM flags
WHERE severity = 'critical'
ORDER BY key;
