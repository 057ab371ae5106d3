-- name: clipping_fraction
-- version: 1
-- analyzer: integrity
-- grain: episode
-- unit: fraction of frames
-- better: lower
-- needs: frames(action, frame_index, gripper_dims)
-- description: Fraction of frames where a non-gripper action dimension sits at its episode extreme for 3 or more identical frames (saturation).
-- citation: signal clipping detection by flat runs at the extremes (e.g. audio clipping detectors)
-- negligible: 0.02
-- relative: dataset
-- usage: clipping_fraction(action, frame_index, gripper_dims)
CREATE OR REPLACE MACRO clipping_fraction(action, frame_index, gripper_dims) AS
    calibra_clipping_fraction(list(action ORDER BY frame_index), any_value(gripper_dims));  -- gripper dimensions are excluded: they rest at their limits by design
