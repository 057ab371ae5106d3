-- outliers: episodes whose metric value stands out from the dataset by the modified z-score
-- (Iglewicz & Hoaglin 1993): M = 0.6745 (x - median) / MAD, |M| > 3.5. Where the MAD is zero
-- (half the episodes or more share one value), that shared value is the norm and every episode that
-- differs from it by more than the macro's `negligible` stands out; M is then reported with the mean
-- absolute deviation standing in: M = (x - median) / (1.253314 MeanAD). A difference below
-- `negligible` (metrics_catalog) is never an outlier.
CREATE OR REPLACE VIEW outliers AS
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
SELECT sc.episode_index, sc.metric, sc.value, sc.median, sc.modified_z,
       CASE WHEN sc.modified_z > 0 THEN 'high' ELSE 'low' END AS direction,
       (mc.better = 'lower' AND sc.modified_z > 0) OR (mc.better = 'higher' AND sc.modified_z < 0) AS is_worse
FROM scored sc JOIN metrics_catalog mc ON mc.name = sc.metric
WHERE (abs(sc.modified_z) > 3.5 OR sc.mad = 0)
  AND abs(sc.value - sc.median) > mc.negligible;  -- rounding noise is not an outlier
