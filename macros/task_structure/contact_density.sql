-- name: contact_density
-- version: 1
-- analyzer: task_structure
-- grain: episode
-- unit: fraction of frames
-- better: none
-- needs: trajectories(timestamps, actions, states, fps, jerk_sigma, gripper_dims, action_low, action_high, state_low, state_high)
-- description: Fraction of frames whose tracking error |a - s| exceeds median + 3 * 1.4826 * MAD of the episode's errors: the arm held back by something, a proxy for contact without force sensing. NULL when widths differ.
-- citation: contact detection from position tracking error (momentum-observer-free residual, cf. Haddadin et al. 2017, IEEE T-RO 33(6))
-- negligible: 0.02
-- usage: contact_density(...) over the trajectories view (calibra.metrics.udfs)
CREATE OR REPLACE MACRO contact_density(timestamps, actions, states, fps, jerk_sigma, gripper_dims, action_low, action_high, state_low, state_high) AS
    (calibra_trajectory_metrics(timestamps, actions, states, fps, jerk_sigma, gripper_dims, action_low, action_high, state_low, state_high)).contact_density;
    -- numpy: calibra.metrics.compute_contact_density
