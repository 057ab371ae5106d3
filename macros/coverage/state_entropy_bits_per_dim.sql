-- name: state_entropy_bits_per_dim
-- version: 1
-- analyzer: coverage
-- grain: episode
-- unit: bits
-- better: higher
-- needs: frames(state, frame_index, state_low, state_high)
-- description: Shannon entropy of a 32-bin histogram per state dimension over the dataset's range of that dimension, averaged over dimensions (0 to 5 bits).
-- citation: Shannon 1948; state-visitation entropy as a coverage measure (Hazan et al. 2019, ICML)
-- negligible: 0.1
-- relative: dataset
-- usage: state_entropy_bits_per_dim(state, frame_index, state_low, state_high)
CREATE OR REPLACE MACRO state_entropy_bits_per_dim(state, frame_index, state_low, state_high) AS
    calibra_entropy(list(state ORDER BY frame_index), any_value(state_low), any_value(state_high));  -- bins span the whole dataset's range, so episodes compare
