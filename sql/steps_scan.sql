-- The SELECT of the steps view over some of the landed files: the view reads them all; the
-- engine's frames pass reads them a group of files at a time (frames.sql).
SELECT
    CAST({{ columns.episode_index }} AS BIGINT) AS episode_index,
    CAST({{ columns.frame_index }} AS BIGINT) AS frame_index,
    CAST({{ columns.timestamp }} AS DOUBLE) AS timestamp,
    CAST({{ columns.action }} AS FLOAT[]) AS action,
    CAST({{ columns.state }} AS FLOAT[]) AS state,
    CAST({{ columns.get("camera_timestamps", "NULL") }} AS DOUBLE[]) AS camera_timestamps{% for c in extra_columns %},
    {{ c | ident }}{% endfor %}
FROM read_parquet({{ files_glob | literal if files_glob else files | sql_list }}, union_by_name = {{ union_by_name }})
