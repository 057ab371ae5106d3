-- The episodes that stand out, worst first; those in a metric's worse direction lead.
SELECT episode_index, metric, value, median, modified_z, rule, direction, is_worse
FROM outliers
ORDER BY is_worse DESC, abs(modified_z) DESC, episode_index
LIMIT $limit;
