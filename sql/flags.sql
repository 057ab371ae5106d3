-- flags: what is wrong, in one table: landing findings plus episodes that stand out in a metric
-- in the direction the metric calls worse (outliers in the better direction are not flagged).
CREATE OR REPLACE VIEW flags AS
SELECT scope, episode_index, "check" AS metric, NULL::DOUBLE AS value, NULL::DOUBLE AS threshold,
       severity, message
FROM findings
UNION ALL
SELECT 'episode' AS scope, episode_index, metric, value, 3.5 AS threshold, 'warning' AS severity,
       printf('%s = %.4g is %s (modified z %.1f, dataset median %.4g)',
              metric, value, direction, modified_z, median) AS message
FROM outliers
WHERE is_worse;
