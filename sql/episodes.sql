-- episodes: one row per episode found in the data (episode_index, n_frames, duration_s, fps, task,
-- declared_length from meta/, source_file).
CREATE OR REPLACE VIEW episodes AS
SELECT * EXCLUDE (source_key)
FROM read_parquet({{ folder | path_literal('episodes.parquet') }});
