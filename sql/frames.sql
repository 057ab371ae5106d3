-- frames: each frame's action and state with the dataset constants beside it, the input of the
-- motion metrics (which aggregate an episode's frames in frame_index order).
CREATE OR REPLACE VIEW frames AS
SELECT s.episode_index, s.frame_index, s.timestamp, s.action, s.state, c.*
FROM steps s CROSS JOIN dataset_constants c;
