-- episode_features: vector-valued per-episode features (action_signature: the action trajectory
-- resampled to 32 instants, flattened), for near-duplicates and coreset selection.
CREATE OR REPLACE VIEW episode_features AS
SELECT episode_index{% for f in features %}, {{ f | ident }}{% endfor %}
FROM read_parquet({{ folder | path_literal('episode_metrics.parquet') }});
