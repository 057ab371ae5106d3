-- The findings certification reads besides its rules: critical and warning flags from landing,
-- the clock and meta/stats.json (integrity counts are rules of their own).
SELECT source, metric, severity, message, episode_index
FROM flags
WHERE source IN (SELECT unnest($sources)) AND severity IN ('critical', 'warning');
