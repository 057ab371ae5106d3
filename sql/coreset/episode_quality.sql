-- Each episode's quality score in [0, 1]: the weighted mean of its points on the score curves.
WITH scored AS (
{% include "reports/episode_points.sql" %}
)
SELECT episode_index, sum(weight * points) / sum(weight) AS quality
FROM scored
GROUP BY episode_index
ORDER BY episode_index;
