-- step_intervals: each frame (with its action and state) with the interval since the previous frame of its episode (dt, NULL
-- on the first frame) and the nominal period P = 1 / fps declared by the dataset.
CREATE OR REPLACE VIEW step_intervals AS
SELECT
    episode_index,
    frame_index,
    timestamp,
    action,
    state,
    camera_timestamps,
    timestamp - lag(timestamp) OVER (PARTITION BY episode_index ORDER BY frame_index) AS dt,
    {{ period }}::DOUBLE AS period
FROM steps;
