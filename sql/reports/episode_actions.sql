-- One episode's actions in frame order (for the HTML report's traces); never an image column.
SELECT list(timestamp ORDER BY frame_index) AS timestamps, list(action ORDER BY frame_index) AS actions
FROM steps
WHERE episode_index = $episode;
