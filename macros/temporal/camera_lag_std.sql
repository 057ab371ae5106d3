-- name: camera_lag_std
-- version: 1
-- analyzer: temporal
-- grain: episode
-- unit: seconds
-- better: lower
-- needs: step_intervals(timestamp, camera_timestamps)
-- description: Standard deviation over frames of the cameras' capture-time offset from the frame's timestamp (averaged over cameras); NULL where the data holds no per-camera timestamp columns.
-- citation: camera-to-state synchronisation error, cf. LeRobot's tolerance_s check of video frame timestamps (huggingface/lerobot)
-- negligible: 0.002
-- usage: camera_lag_std(timestamp, camera_timestamps)
CREATE OR REPLACE MACRO camera_lag_std(timestamp, camera_timestamps) AS
    stddev_samp(list_avg(list_transform(camera_timestamps, lambda c: c - timestamp)));  -- NULL without cameras
