-- outliers: episodes whose metric value stands out from the dataset (episode_scores): modified
-- z beyond 3.5, or, where the MAD is zero (the shared value is the norm), any difference from the
-- median beyond the macro's `negligible`. A difference below `negligible` (metrics_catalog) is
-- never an outlier. `rule` says which test an episode met: 'modified_z' or 'off_shared_value'.
CREATE OR REPLACE VIEW outliers AS
SELECT episode_index, metric, value, median, modified_z,
       CASE WHEN abs(modified_z) > 3.5 THEN 'modified_z' ELSE 'off_shared_value' END AS rule,
       CASE WHEN modified_z > 0 THEN 'high' ELSE 'low' END AS direction,
       (better = 'lower' AND modified_z > 0) OR (better = 'higher' AND modified_z < 0) AS is_worse
FROM episode_scores
WHERE (abs(modified_z) > 3.5 OR mad = 0)
  AND abs(value - median) > negligible;  -- rounding noise is not an outlier
