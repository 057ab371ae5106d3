-- name: state_entropy_bits_per_dim
-- version: 1
-- analyzer: coverage
-- grain: episode
-- unit: bits
-- better: higher
-- needs: trajectories(timestamps, actions, states, fps, jerk_sigma, gripper_dims, action_low, action_high, state_low, state_high)
-- description: Shannon entropy of a 32-bin histogram per state dimension over the dataset's range of that dimension, averaged over dimensions (0 to 5 bits).
-- citation: Shannon 1948; state-visitation entropy as a coverage measure (Hazan et al. 2019, ICML)
-- negligible: 0.1
-- relative: dataset
-- usage: state_entropy_bits_per_dim(...) over the trajectories view (calibra.metrics.udfs)
CREATE OR REPLACE MACRO state_entropy_bits_per_dim(timestamps, actions, states, fps, jerk_sigma, gripper_dims, action_low, action_high, state_low, state_high) AS
    (calibra_trajectory_metrics(timestamps, actions, states, fps, jerk_sigma, gripper_dims, action_low, action_high, state_low, state_high)).state_entropy_bits_per_dim;
    -- bins span the whole dataset's range, so episodes compare
