-- A bounded sample of one side's frames, the same frames on every run and on every machine: a
-- hash of (episode, frame) below a cut-off that keeps about $keep of the frames.
SELECT episode_index, frame_index, action{% if with_state %}, state{% endif %}
FROM {{ side }}.steps
WHERE hash(episode_index, frame_index) % 1000003 < $keep * 1000003
ORDER BY episode_index, frame_index;
