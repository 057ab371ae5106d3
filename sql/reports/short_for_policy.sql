-- Episodes shorter than a policy's action chunk: they cannot fill a single prediction window.
SELECT episode_index, n_frames, $chunk::BIGINT AS chunk
FROM episode_metrics
WHERE n_frames < $chunk
ORDER BY n_frames, episode_index;
