-- coreset: the last `calibra prune` of this dataset, one row per episode: decision (keep,
-- quality_fail, diversity_pruned), rank in the selection order, quality and diversity scores,
-- the quality thresholds it broke, and the strategy.
CREATE OR REPLACE VIEW coreset AS
SELECT *
FROM read_parquet({{ folder | path_literal('coreset.parquet') }});
