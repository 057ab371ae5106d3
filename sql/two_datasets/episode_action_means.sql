-- Each episode's mean action vector (per dimension), for choosing the sim episodes nearest the
-- real distribution.
WITH v AS (
    SELECT episode_index, unnest(generate_series(1, len(action))) AS d, unnest(action)::DOUBLE AS x
    FROM {{ side }}.steps
)
SELECT episode_index, list(m ORDER BY d) AS mean_action
FROM (SELECT episode_index, d, avg(x) FILTER (WHERE isfinite(x)) AS m FROM v GROUP BY ALL)
GROUP BY episode_index
ORDER BY episode_index;
