-- score: every curve metric scored per episode through its curve (episode_points) and averaged. A
-- curve goes from 1 point at `good` to 0 at `bad`, linearly (good < bad: lower is better; good > bad:
-- higher is better).
WITH scored AS (
{% include "reports/episode_points.sql" %}
)
SELECT c.dimension, c.metric, c.weight, c.good, c.bad,
       count(s.points) AS n_episodes,
       avg(s.points) AS points,
       avg(s.value) AS mean,
       count(*) FILTER (WHERE s.points < 0.5) AS episodes_below_half
FROM score_curves c
LEFT JOIN scored s USING (metric)
GROUP BY ALL
ORDER BY c.dimension, c.metric;
