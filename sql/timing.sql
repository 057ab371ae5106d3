-- timing: how the dataset's clock behaves, in one row (a table: it scans every frame once). LeRobot's recorder writes
-- timestamp = frame_index / fps, so on such data jitter and dropout read zero by construction;
-- on_grid says so. measured_fps is 1 / median(dt), to hold against the declared fps.
CREATE OR REPLACE TABLE timing AS
WITH offsets AS (
    SELECT episode_index, dt, period,
           abs((timestamp - first_value(timestamp) OVER (PARTITION BY episode_index ORDER BY frame_index))
               - frame_index * period) AS offset_s
    FROM step_intervals
)
SELECT
    count(*) AS n_frames,
    max(offset_s) AS max_grid_offset_s,
    -- Float32 timestamps of a long episode carry about 1e-6 s of rounding; a thousandth of a
    -- period is far above that and far below any real clock's jitter.
    coalesce(max(offset_s) < 0.001 * any_value(period), true) AS on_grid,
    median(dt) AS median_dt_s,
    1.0 / nullif(median(dt), 0) AS measured_fps,
    1.0 / any_value(period) AS declared_fps,
    min(dt) AS min_dt_s,
    max(dt) AS max_dt_s,
    count(*) FILTER (WHERE dt <= 0) AS non_increasing_steps,
    list(DISTINCT episode_index ORDER BY episode_index) FILTER (WHERE dt <= 0) AS non_increasing_episodes
FROM offsets;
