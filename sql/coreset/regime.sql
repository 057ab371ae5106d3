-- What the metrics table says about the dataset's noise, for diagnose_regime: mean jerk-spike and
-- velocity-discontinuity rates (their ratio tells contact from glitches), the median length, and
-- the integrity counts that mean corruption at any size.
SELECT count(*) AS n_episodes,
       avg(jerk_spike_rate) AS mean_spike_rate,
       avg(vel_disc_rate) AS mean_vel_disc_rate,
       avg(vel_disc_rate) / nullif(avg(jerk_spike_rate), 0) AS vel_disc_to_spike,
       median(n_frames) AS median_length,
       count(*) FILTER (WHERE coalesce(nan_count, 0) > 0) AS nan_episodes,
       count(*) FILTER (WHERE coalesce(frame_index_gaps, 0) > 0) AS gap_episodes,
       count(*) FILTER (WHERE coalesce(dropout_rate, 0) > $max_dropout) AS dropout_episodes
FROM episode_metrics;
