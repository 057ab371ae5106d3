-- episode_points: every curve metric of score_curves scored on every episode (one row per episode and
-- metric: dimension, weight, value, points in [0, 1]); included by score and by the coreset's
-- per-episode quality. near_duplicate and short_episode are per-episode 0/1 indicators derived here;
-- NULL values (a metric undefined on an episode) are left out, as UNPIVOT drops them.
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
)
SELECT c.dimension, c.metric, c.weight, c.good, c.bad, l.episode_index, l.value,
       greatest(0.0, least(1.0, (c.bad - l.value) / (c.bad - c.good))) AS points
FROM score_curves c
JOIN long l USING (metric)
WHERE isfinite(l.value)
