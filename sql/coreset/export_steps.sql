-- One episode's frames for an export from a source that is not LeRobot: the canonical columns.
SELECT frame_index, timestamp, action, state
FROM steps
WHERE episode_index = $episode
ORDER BY frame_index;
