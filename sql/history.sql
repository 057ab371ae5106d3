-- The history of `calibra run` (append-only: one folder per run under <workspace>/history/runs,
-- written whole or not at all): audit_runs (run x dataset), metric_history (run x dataset x
-- metric: mean and interval, the definition's key), check_results (run x dataset x check).
CREATE OR REPLACE VIEW audit_runs AS
SELECT * FROM read_parquet({{ runs | literal }} || '/*/audit_runs.parquet', union_by_name = true);

CREATE OR REPLACE VIEW metric_history AS
SELECT * FROM read_parquet({{ runs | literal }} || '/*/metric_history.parquet', union_by_name = true);

CREATE OR REPLACE VIEW check_results AS
SELECT * FROM read_parquet({{ runs | literal }} || '/*/check_results.parquet', union_by_name = true);
