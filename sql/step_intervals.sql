-- step_intervals: each frame's clock — the interval since the previous frame of its episode (dt,
-- NULL on the first frame) and the nominal period P = 1 / fps declared by the dataset (each
-- episode's own where the episodes run at different rates). The vectors are left out: a window
-- over them would sort and hold every action and state (SQL macros that read vectors use the
-- steps view; Python metrics get them flat).
CREATE OR REPLACE VIEW step_intervals AS
SELECT
    s.episode_index,
    s.frame_index,
    s.timestamp,
    s.camera_timestamps,
    s.timestamp - lag(s.timestamp) OVER (PARTITION BY s.episode_index ORDER BY s.frame_index) AS dt,
{% if rates_differ %}
    1.0 / r.fps AS period
FROM steps s
LEFT JOIN (SELECT episode_index, fps FROM read_parquet({{ folder | path_literal('episodes.parquet') }})) r
    USING (episode_index);
{% else %}
    {{ period }}::DOUBLE AS period
FROM steps s;
{% endif %}
