-- episode_scores: how far every episode's value of every metric stands from the dataset, by the
-- modified z-score (Iglewicz & Hoaglin 1993): M = 0.6745 (x - median) / MAD. Where the MAD is
-- zero (half the episodes or more share one value), the mean absolute deviation stands in:
-- M = (x - median) / (1.253314 MeanAD). Metrics defined on fewer than 5 episodes get no score.
-- `worse_z` is M signed so that positive is the worse direction (|M| where neither is better).
-- The outliers view, the HTML report's strip and every other reader take M from here.
-- A table, not a view: computed once when the catalog is built (every input is fixed until the
-- next build), it is read by outliers, flags and every report; as a view it cost 30 ms a query.
CREATE OR REPLACE TABLE episode_scores AS
WITH long AS (
    UNPIVOT (SELECT episode_index, COLUMNS(* EXCLUDE (episode_index))::DOUBLE FROM episode_metrics)
    ON COLUMNS(* EXCLUDE (episode_index)) INTO NAME metric VALUE value
),
centre AS (
    SELECT metric, median(value) AS median FROM long WHERE isfinite(value) GROUP BY metric
),
spread AS (
    SELECT l.metric, c.median,
           median(abs(l.value - c.median)) AS mad,
           avg(abs(l.value - c.median)) AS mean_ad
    FROM long l JOIN centre c USING (metric)
    WHERE isfinite(l.value)
    GROUP BY l.metric, c.median
    HAVING count(*) >= 5  -- a median and MAD of fewer episodes say nothing about "standing out"
),
scored AS (
    SELECT l.episode_index, l.metric, l.value, s.median, s.mad,
           CASE WHEN s.mad > 0 THEN 0.6745 * (l.value - s.median) / s.mad
                WHEN s.mean_ad > 0 THEN (l.value - s.median) / (1.253314 * s.mean_ad)
           END AS modified_z
    FROM long l JOIN spread s USING (metric)
)
SELECT sc.episode_index, sc.metric, sc.value, sc.median, sc.mad, sc.modified_z,
       CASE mc.better WHEN 'lower' THEN sc.modified_z WHEN 'higher' THEN -sc.modified_z
                      ELSE abs(sc.modified_z) END AS worse_z,
       mc.better, mc.negligible
FROM scored sc JOIN metrics_catalog mc ON mc.name = sc.metric;
