-- For a generated dataset: each planted defect and whether a flag names its episode.
SELECT p.kind AS defect,
       count(DISTINCT p.episode_index) AS planted,
       count(DISTINCT f.episode_index) AS flagged,
       string_agg(DISTINCT f.metric, ', ' ORDER BY f.metric) AS flagged_by
FROM planted p
LEFT JOIN flags f ON f.episode_index = p.episode_index AND f.scope = 'episode'
GROUP BY p.kind
ORDER BY p.kind;
