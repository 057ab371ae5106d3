-- The episodes that break a metric check's comparison on their own value (a check on the mean,
-- or a percentile, names the episodes beyond its threshold), worst first; NaN and NULL are left out.
SELECT episode_index, {{ metric | ident }}::DOUBLE AS value
FROM episode_metrics
WHERE isfinite({{ metric | ident }}::DOUBLE) AND NOT ({{ metric | ident }}::DOUBLE {{ op }} $threshold)
ORDER BY value {{ "DESC" if op in ("<", "<=") else "ASC" }}, episode_index
LIMIT $limit;
