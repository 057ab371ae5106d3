-- name: stuck_joint_fraction
-- version: 1
-- analyzer: integrity
-- grain: episode
-- unit: fraction of commanded frames
-- better: lower
-- needs: frames(action, state, frame_index)
-- description: For the worst joint, the fraction of frames it is commanded to move (|da| >= 5% of its p95) while its state does not change at all.
-- citation: actuator fault detection by command/response mismatch (Isermann 2006, Fault-Diagnosis Systems)
-- negligible: 0.05
-- usage: stuck_joint_fraction(action, state, frame_index)
CREATE OR REPLACE MACRO stuck_joint_fraction(action, state, frame_index) AS
    calibra_stuck_joint_fraction(list(action ORDER BY frame_index), list(state ORDER BY frame_index));  -- numpy: calibra.metrics.compute_stuck_joint_fraction
