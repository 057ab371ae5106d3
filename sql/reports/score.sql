-- score: every curve metric scored per episode through its curve and averaged. A curve goes from
-- 1 point at `good` to 0 at `bad`, linearly (good < bad: lower is better; good > bad: higher is
-- better). near_duplicate and short_episode are per-episode 0/1 indicators derived here. NULL values
-- (a metric undefined on an episode) are left out, as UNPIVOT drops them.
WITH per_episode AS (
    SELECT episode_index,
{%- for m in metric_columns %}
           {{ m | ident }}::DOUBLE AS {{ m | ident }},
{%- endfor %}
           (episode_index IN (SELECT episode_b FROM near_duplicates))::INT::DOUBLE AS near_duplicate,
           (n_frames < 0.5 * (SELECT median(n_frames) FROM episode_metrics))::INT::DOUBLE AS short_episode
    FROM episode_metrics
),
long AS (
    UNPIVOT per_episode ON COLUMNS(* EXCLUDE (episode_index)) INTO NAME metric VALUE value
),
scored AS (
    SELECT c.dimension, c.metric, c.weight, c.good, c.bad, l.episode_index, l.value,
           greatest(0.0, least(1.0, (c.bad - l.value) / (c.bad - c.good))) AS points
    FROM score_curves c
    JOIN long l USING (metric)
    WHERE isfinite(l.value)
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
