-- name: grasp_events
-- version: 1
-- analyzer: task_structure
-- grain: episode
-- unit: events
-- better: none
-- needs: frames(action, frame_index, gripper_dims, action_low, action_high)
-- description: Close-and-open cycles of the gripper dimensions: side changes of the signal across the middle of its dataset range (10% hysteresis) / 2, rounded up. NULL without a gripper.
-- citation: grasp segmentation from gripper aperture (e.g. MimicGen subtask boundaries, Mandlekar et al. 2023)
-- negligible: 0.5
-- relative: dataset
-- usage: grasp_events(action, frame_index, gripper_dims, action_low, action_high)
CREATE OR REPLACE MACRO grasp_events(action, frame_index, gripper_dims, action_low, action_high) AS
    calibra_grasp_events(list(action ORDER BY frame_index), any_value(gripper_dims), any_value(action_low), any_value(action_high));  -- gripper dimensions: names containing 'gripper', or --gripper-dims
