-- One row per (episode, data file): frame count, time span and, where the Parquet type does not
-- fix it, the range of action and state widths; success where frames carry next.success.
-- Reads only these columns, never the images.
SELECT episode_index::BIGINT AS episode_index,
       filename,
       count(*) AS n_frames,
       min({{ timestamp }})::DOUBLE AS t0,
       max({{ timestamp }})::DOUBLE AS t1,
       {{ width("min", action) }} AS action_dim_min,
       {{ width("max", action) }} AS action_dim_max,
       {{ width("min", state) }} AS state_dim_min,
       {{ width("max", state) }} AS state_dim_max,
       {{ "min(\"index\")" if has_index else "NULL" }} AS index_min,
       {{ "max(\"index\")" if has_index else "NULL" }} AS index_max,
       -- LeRobot's gym recordings mark success per frame: an episode succeeded if any frame did
       {{ "bool_or(\"next.success\")" if has_success else "NULL" }} AS success
FROM read_parquet($files, filename = true, union_by_name = {{ union_by_name }})
GROUP BY ALL
ORDER BY episode_index, filename
