-- name: grid_offset_s
-- version: 1
-- analyzer: temporal
-- grain: episode
-- unit: seconds
-- better: none
-- needs: step_intervals(timestamp, frame_index, period)
-- description: Range of t_i - i·P over the episode: 0 when every timestamp sits exactly on the frame_index / fps grid, as LeRobot's recorder writes them.
-- citation: LeRobot recorder convention timestamp = frame_index / fps (huggingface/lerobot, lerobot_dataset.py)
-- negligible: 0.0005
-- usage: grid_offset_s(timestamp, frame_index, period)
CREATE OR REPLACE MACRO grid_offset_s(timestamp, frame_index, period) AS
    max(timestamp - frame_index * period) - min(timestamp - frame_index * period);  -- start time cancels
