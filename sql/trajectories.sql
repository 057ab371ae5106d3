-- trajectories: one row per episode with its frames aggregated in frame_index order
-- (timestamps DOUBLE[], actions FLOAT[][], states FLOAT[][]) and the dataset constants beside them:
-- the input of the motion metrics, which run the numpy definitions once per episode.
CREATE OR REPLACE VIEW trajectories AS
SELECT t.*, c.*
FROM (
    SELECT episode_index,
           list(timestamp ORDER BY frame_index) AS timestamps,
           list(action ORDER BY frame_index) AS actions,
           list(state ORDER BY frame_index) AS states
    FROM steps
    GROUP BY episode_index
) t
CROSS JOIN dataset_constants c;
