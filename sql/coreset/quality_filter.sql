-- Stage 1 of prune: each episode with the quality thresholds it breaks (an empty list passes).
-- A NaN or infinite value always fails; a metric undefined on an episode (NULL) fails nothing; a
-- demonstration its source marks as failed (success = false) fails when $drop_failed.
SELECT m.episode_index, m.n_frames, m.jerk_spike_rate, m.vel_disc_rate, m.dropout_rate, m.ldlj,
       list_filter([
           CASE WHEN $drop_failed AND e.success = false THEN 'failed_demo' END,
           CASE WHEN coalesce(m.nan_count, 0) > 0 THEN 'nan_values' END,
           CASE WHEN m.jerk_spike_rate > $max_spike_rate THEN 'jerk_spike_rate' END,
           CASE WHEN m.vel_disc_rate > $max_vel_disc_rate THEN 'vel_disc_rate' END,
           CASE WHEN m.dropout_rate > $max_dropout THEN 'dropout_rate' END,
           CASE WHEN m.ldlj < $min_ldlj THEN 'ldlj' END,
           CASE WHEN m.n_frames < $min_length THEN 'length' END
       ], lambda x: x IS NOT NULL) AS failed
FROM episode_metrics m LEFT JOIN episodes e USING (episode_index)
ORDER BY m.episode_index;
