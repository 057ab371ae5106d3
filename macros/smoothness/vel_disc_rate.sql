-- name: vel_disc_rate
-- version: 1
-- analyzer: smoothness
-- grain: episode
-- unit: fraction of moving frames
-- better: lower
-- needs: frames(timestamp, action, frame_index)
-- description: Fraction of moving frames where the action velocity jumps by more than half the sum of the neighbouring speeds; frames under 5% of the p95 speed do not count.
-- citation: velocity discontinuity as in trajectory segmentation (Flash & Hogan 1985 minimum-jerk model: velocity is continuous)
-- negligible: 0.01
-- usage: vel_disc_rate(timestamp, action, frame_index)
CREATE OR REPLACE MACRO vel_disc_rate(timestamp, action, frame_index) AS
    calibra_vel_disc_rate(list(timestamp ORDER BY frame_index), list(action ORDER BY frame_index));  -- numpy: calibra.metrics.compute_velocity_discontinuity_rate
