-- name: non_increasing_steps
-- version: 1
-- analyzer: integrity
-- grain: episode
-- unit: frames
-- better: lower
-- needs: step_intervals(dt)
-- description: Frames whose timestamp is not after the previous frame's (dt <= 0): a broken clock or reordered frames.
-- citation: monotonic-time requirement of LeRobot's timestamp checks (huggingface/lerobot, check_timestamps_sync)
-- usage: non_increasing_steps(dt)
CREATE OR REPLACE MACRO non_increasing_steps(dt) AS
    count(*) FILTER (WHERE dt <= 0);  -- the first frame's NULL dt never counts
