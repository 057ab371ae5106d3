-- name: action_signature
-- version: 1
-- analyzer: coverage
-- grain: episode
-- table: episode_features
-- unit: action units, 32 x D values
-- better: none
-- needs: frames(action, frame_index)
-- description: The action trajectory resampled to 32 evenly spaced instants of the episode and flattened: the behavioural feature near-duplicates and coreset selection compare.
-- citation: fixed-length trajectory resampling for trajectory similarity (e.g. Dynamic Movement Primitive fitting, Ijspeert et al. 2013)
-- usage: action_signature(action, frame_index)
CREATE OR REPLACE MACRO action_signature(action, frame_index) AS
    calibra_signature(list(action ORDER BY frame_index));  -- DOUBLE[]; standardised per element when compared
