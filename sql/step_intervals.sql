-- step_intervals: each frame's clock — the interval since the previous frame of its episode (dt,
-- NULL on the first frame) and the nominal period P = 1 / fps declared by the dataset. The vectors
-- are left out: a window over them would sort and hold every action and state (SQL macros that
-- read vectors use the steps view; Python metrics get them flat).
CREATE OR REPLACE VIEW step_intervals AS
SELECT
    episode_index,
    frame_index,
    timestamp,
    camera_timestamps,
    timestamp - lag(timestamp) OVER (PARTITION BY episode_index ORDER BY frame_index) AS dt,
    {{ period }}::DOUBLE AS period
FROM steps;
