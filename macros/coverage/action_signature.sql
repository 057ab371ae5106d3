-- name: action_signature
-- version: 1
-- analyzer: coverage
-- grain: episode
-- table: episode_features
-- unit: action units, 32 x D values
-- better: none
-- needs: trajectories(timestamps, actions, states, fps, jerk_sigma, gripper_dims, action_low, action_high, state_low, state_high)
-- description: The action trajectory resampled to 32 evenly spaced instants of the episode and flattened: the behavioural feature near-duplicates and coreset selection compare.
-- citation: fixed-length trajectory resampling for trajectory similarity (e.g. Dynamic Movement Primitive fitting, Ijspeert et al. 2013)
-- usage: action_signature(...) over the trajectories view (calibra.metrics.udfs)
CREATE OR REPLACE MACRO action_signature(timestamps, actions, states, fps, jerk_sigma, gripper_dims, action_low, action_high, state_low, state_high) AS
    (calibra_trajectory_metrics(timestamps, actions, states, fps, jerk_sigma, gripper_dims, action_low, action_high, state_low, state_high)).action_signature;
    -- DOUBLE[]; standardised per element when compared
