-- episode_metrics: the materialised metrics table, one row per episode, one column per metric.
CREATE OR REPLACE VIEW episode_metrics AS
SELECT * EXCLUDE (_source_key)
FROM read_parquet({{ folder | path_literal('episode_metrics.parquet') }});
