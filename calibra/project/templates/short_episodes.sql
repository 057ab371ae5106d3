-- name: no_false_starts
-- severity: warn
-- description: episodes under a third of the median length (false starts)
SELECT episode_index, n_frames
FROM episode_metrics
WHERE n_frames < (SELECT median(n_frames) / 3 FROM episode_metrics)
ORDER BY n_frames
