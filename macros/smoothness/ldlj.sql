-- name: ldlj
-- version: 1
-- analyzer: smoothness
-- grain: episode
-- unit: nats (log of a dimensionless ratio)
-- better: higher
-- needs: frames(timestamp, action, frame_index)
-- description: Log dimensionless jerk of the action velocity: -ln((T^3 / v_peak^2) * integral |d2v/dt2|^2 dt). Negative; nearer zero is smoother.
-- citation: Balasubramanian, Melendez-Calderon, Roby-Brami & Burdet 2015, J NeuroEng Rehabil 12:112; check value -5.81636 (siva82kb/smoothness)
-- negligible: 0.5
-- usage: ldlj(timestamp, action, frame_index)
CREATE OR REPLACE MACRO ldlj(timestamp, action, frame_index) AS
    calibra_ldlj(list(timestamp ORDER BY frame_index), list(action ORDER BY frame_index));  -- velocities are finite differences over the measured frame intervals
