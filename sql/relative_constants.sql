-- What dataset-relative metrics read from dataset_constants (the materialiser hashes it to know
-- when they are stale). Means and stds are left out: they are sums whose last bits vary with
-- DuckDB's parallel order, and must not make an unchanged dataset look changed.
SELECT fps, gripper_dims, jerk_sigma, action_low, action_high, state_low, state_high
FROM dataset_constants
