-- name: n_frames
-- version: 1
-- analyzer: integrity
-- grain: episode
-- unit: frames
-- better: none
-- needs: step_intervals(frame_index)
-- description: Number of frames recorded in the episode, as read from the data (not from meta/).
-- citation: LeRobot dataset format, meta/episodes `length` (huggingface/lerobot)
-- usage: n_frames(frame_index)
CREATE OR REPLACE MACRO n_frames(frame_index) AS
    count(frame_index);  -- every frame counts once; frame_index is never NULL in a landed episode
