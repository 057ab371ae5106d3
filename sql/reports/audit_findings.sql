-- What is wrong with the dataset as a whole and with its files, most severe first (the
-- per-episode outliers have their own table).
SELECT source, scope, episode_index, metric AS "check", severity, message
FROM flags
WHERE source <> 'outlier'
ORDER BY list_position(['critical', 'warning', 'info'], severity), source, "check", episode_index;
