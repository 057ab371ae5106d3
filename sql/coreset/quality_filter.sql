-- Stage 1 of prune: each episode with the quality thresholds it breaks (an empty list passes).
-- A NaN or infinite value always fails; a metric undefined on an episode (NULL) fails nothing.
SELECT episode_index, n_frames, jerk_spike_rate, vel_disc_rate, dropout_rate, ldlj,
       list_filter([
           CASE WHEN coalesce(nan_count, 0) > 0 THEN 'nan_values' END,
           CASE WHEN jerk_spike_rate > $max_spike_rate THEN 'jerk_spike_rate' END,
           CASE WHEN vel_disc_rate > $max_vel_disc_rate THEN 'vel_disc_rate' END,
           CASE WHEN dropout_rate > $max_dropout THEN 'dropout_rate' END,
           CASE WHEN ldlj < $min_ldlj THEN 'ldlj' END,
           CASE WHEN n_frames < $min_length THEN 'length' END
       ], lambda x: x IS NOT NULL) AS failed
FROM episode_metrics
ORDER BY episode_index;
