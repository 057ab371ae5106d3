-- The episodes with the most worse-direction flags (outliers, integrity counts, near-duplicates),
-- most flagged first: the ones whose action traces the HTML report draws.
SELECT episode_index, count(*) AS n_flags, list(DISTINCT metric ORDER BY metric) AS metrics
FROM flags
WHERE scope = 'episode' AND episode_index IS NOT NULL AND severity IN ('critical', 'warning')
GROUP BY episode_index
ORDER BY n_flags DESC, episode_index
LIMIT $limit;
