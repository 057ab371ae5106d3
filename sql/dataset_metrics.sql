-- dataset_metrics: each metric's mean over episodes with a 95% bootstrap interval (resampled over
-- episodes, not steps), the number of episodes it is defined on, and the macro version.
CREATE OR REPLACE VIEW dataset_metrics AS
SELECT *
FROM read_parquet({{ folder | path_literal('dataset_metrics.parquet') }});
