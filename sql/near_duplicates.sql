-- near_duplicates: pairs of episodes whose action signatures differ by less than `threshold` RMS
-- (in units of each element's standard deviation over the dataset); episode_b is the later one.
CREATE OR REPLACE VIEW near_duplicates AS
SELECT *
FROM read_parquet({{ folder | path_literal('near_duplicates.parquet') }});
