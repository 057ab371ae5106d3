-- name: pca_top2_variance
-- version: 1
-- analyzer: coverage
-- grain: episode
-- unit: fraction of variance
-- better: none
-- needs: trajectories(timestamps, actions, states, fps, jerk_sigma, gripper_dims, action_low, action_high, state_low, state_high)
-- description: Share of the episode's (standardised) action variance in its first two principal components.
-- citation: principal component analysis (Pearson 1901; Jolliffe 2002)
-- negligible: 0.05
-- usage: pca_top2_variance(...) over the trajectories view (calibra.metrics.udfs)
CREATE OR REPLACE MACRO pca_top2_variance(timestamps, actions, states, fps, jerk_sigma, gripper_dims, action_low, action_high, state_low, state_high) AS
    (calibra_trajectory_metrics(timestamps, actions, states, fps, jerk_sigma, gripper_dims, action_low, action_high, state_low, state_high)).pca_top2_variance;
    -- numpy: calibra.metrics.compute_pca_top2_variance
