-- name: grasp_events
-- version: 1
-- analyzer: task_structure
-- grain: episode
-- unit: events
-- better: none
-- needs: trajectories(timestamps, actions, states, fps, jerk_sigma, gripper_dims, action_low, action_high, state_low, state_high)
-- description: Close-and-open cycles of the gripper dimensions: side changes of the signal across the middle of its dataset range (10% hysteresis) / 2, rounded up. NULL without a gripper.
-- citation: grasp segmentation from gripper aperture (e.g. MimicGen subtask boundaries, Mandlekar et al. 2023)
-- negligible: 0.5
-- relative: dataset
-- usage: grasp_events(...) over the trajectories view (calibra.metrics.udfs)
CREATE OR REPLACE MACRO grasp_events(timestamps, actions, states, fps, jerk_sigma, gripper_dims, action_low, action_high, state_low, state_high) AS
    (calibra_trajectory_metrics(timestamps, actions, states, fps, jerk_sigma, gripper_dims, action_low, action_high, state_low, state_high)).grasp_events;
    -- gripper dimensions: names containing 'gripper', or --gripper-dims
