-- A bounded, repeatable sample of one side's transitions (state, action, next state) inside
-- episodes, for the dynamics gap: the same hash rule as sample_frames.
WITH t AS (
    SELECT episode_index, frame_index, state, action,
           lead(state) OVER (PARTITION BY episode_index ORDER BY frame_index) AS next_state
    FROM {{ side }}.steps
)
SELECT episode_index, state, action, next_state
FROM t
WHERE next_state IS NOT NULL AND hash(episode_index, frame_index) % 1000003 < $keep * 1000003
ORDER BY episode_index, frame_index;
