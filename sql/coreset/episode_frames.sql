-- The frames of the episodes a selection strategy models (world-model): state and action in
-- frame order, never an image column.
SELECT episode_index, action, state
FROM steps
WHERE episode_index IN (SELECT unnest($episodes))
ORDER BY episode_index, frame_index;
