-- episodes: one row per episode found in the data (episode_index, n_frames, duration_s, fps, task,
-- declared_length from meta/, source_file, success where the source records it, else NULL).
CREATE OR REPLACE VIEW episodes AS
SELECT * EXCLUDE (source_key){% if "success" not in episode_columns %}, NULL::BOOLEAN AS success{% endif %}
FROM read_parquet({{ folder | path_literal('episodes.parquet') }});
