-- The HTML report's per-episode strip: every episode's modified z, worse direction positive.
SELECT metric, episode_index, worse_z
FROM episode_scores
WHERE worse_z IS NOT NULL
