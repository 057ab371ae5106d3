-- name: frame_index_gaps
-- version: 1
-- analyzer: integrity
-- grain: episode
-- unit: frames
-- better: lower
-- needs: step_intervals(frame_index)
-- description: Frame indices missing from or repeated in the episode's 0..n-1 run (an episode that does not start at 0 counts its offset): broken episode boundaries or lost rows.
-- citation: LeRobot dataset format: frame_index runs 0..length-1 within each episode (huggingface/lerobot)
-- usage: frame_index_gaps(frame_index)
CREATE OR REPLACE MACRO frame_index_gaps(frame_index) AS
    (max(frame_index) + 1 - count(DISTINCT frame_index))  -- indices missing below the largest, including a late start
    + (count(frame_index) - count(DISTINCT frame_index));  -- indices written twice
