-- timing: how the dataset's clock behaves, in one row, from the per-episode temporal metrics.
-- LeRobot's recorder writes timestamp = frame_index / fps, so on such data jitter and dropout read
-- zero by construction; on_grid says so. measured_fps is 1 / the median episode's median interval,
-- to hold against the declared fps (none where the episodes run at different rates).
CREATE OR REPLACE VIEW timing AS
SELECT
    sum(n_frames)::BIGINT AS n_frames,
    max(grid_offset_s) AS max_grid_offset_s,
    -- Float32 timestamps of a long episode carry about 1e-6 s of rounding; a thousandth of a
    -- period is far above that and far below any real clock's jitter.
    coalesce(max(grid_offset_s) < 0.001 * {{ period }}, true) AS on_grid,
    median(median_dt_s) AS median_dt_s,
    1.0 / nullif(median(median_dt_s), 0) AS measured_fps,
    {% if rates_differ %}NULL::DOUBLE{% else %}1.0 / {{ period }}{% endif %} AS declared_fps,
    sum(non_increasing_steps)::BIGINT AS non_increasing_steps,
    list(episode_index ORDER BY episode_index) FILTER (WHERE non_increasing_steps > 0) AS non_increasing_episodes
FROM episode_metrics;
