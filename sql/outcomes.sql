-- outcomes: the success rates measured after training on a dataset (calibra predict
-- --record-outcome), one Parquet file per record under <workspace>/outcomes, append-only.
CREATE OR REPLACE VIEW outcomes AS
SELECT * FROM read_parquet({{ folder | literal }} || '/*.parquet', union_by_name = true);
