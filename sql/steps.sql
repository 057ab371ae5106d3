-- steps: one row per frame in canonical columns (DESIGN.md). It reads the landed Parquet in place,
-- and DuckDB reads only the columns a query names, so image columns are never touched.
CREATE OR REPLACE VIEW steps AS
SELECT
    CAST({{ columns.episode_index }} AS BIGINT) AS episode_index,
    CAST({{ columns.frame_index }} AS BIGINT) AS frame_index,
    CAST({{ columns.timestamp }} AS DOUBLE) AS timestamp,
    CAST({{ columns.action }} AS FLOAT[]) AS action,
    CAST({{ columns.state }} AS FLOAT[]) AS state,
    CAST({{ columns.get("camera_timestamps", "NULL") }} AS DOUBLE[]) AS camera_timestamps{% for c in extra_columns %},
    {{ c | ident }}{% endfor %}
FROM read_parquet({{ files | sql_list }}, union_by_name = {{ union_by_name }});
