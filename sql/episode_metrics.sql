-- episode_metrics: the materialised metrics table, one row per episode, one column per scalar
-- metric (vector features are in episode_features).
CREATE OR REPLACE VIEW episode_metrics AS
SELECT * EXCLUDE (_source_key{% for c in hidden %}, {{ c | ident }}{% endfor %}{% for f in features %}, {{ f | ident }}{% endfor %})
FROM read_parquet({{ folder | path_literal('episode_metrics.parquet') }});
