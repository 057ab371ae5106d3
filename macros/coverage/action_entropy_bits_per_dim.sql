-- name: action_entropy_bits_per_dim
-- version: 1
-- analyzer: coverage
-- grain: episode
-- unit: bits
-- better: higher
-- needs: frames(action, frame_index, action_low, action_high)
-- description: Shannon entropy of a 32-bin histogram per action dimension over the dataset's range of that dimension, averaged over dimensions (0 to 5 bits).
-- citation: Shannon 1948; state-visitation entropy as a coverage measure (Hazan et al. 2019, ICML)
-- negligible: 0.1
-- relative: dataset
-- usage: action_entropy_bits_per_dim(action, frame_index, action_low, action_high)
CREATE OR REPLACE MACRO action_entropy_bits_per_dim(action, frame_index, action_low, action_high) AS
    calibra_entropy(list(action ORDER BY frame_index), any_value(action_low), any_value(action_high));  -- bins span the whole dataset's range, so episodes compare
