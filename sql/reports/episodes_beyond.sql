-- The episodes whose value of one metric lies beyond an edge on its worse side (above it where
-- lower is better, below it where higher is better), worst first: what compare recommends pruning.
SELECT episode_index, {{ metric | ident }}::DOUBLE AS value
FROM episode_metrics
WHERE {{ metric | ident }} {{ ">" if lower_is_better else "<" }} $edge
ORDER BY value {{ "DESC" if lower_is_better else "ASC" }}, episode_index
LIMIT $limit;
