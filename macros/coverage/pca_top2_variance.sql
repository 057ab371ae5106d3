-- name: pca_top2_variance
-- version: 1
-- analyzer: coverage
-- grain: episode
-- unit: fraction of variance
-- better: none
-- needs: frames(action, frame_index)
-- description: Share of the episode's (standardised) action variance in its first two principal components.
-- citation: principal component analysis (Pearson 1901; Jolliffe 2002)
-- negligible: 0.05
-- usage: pca_top2_variance(action, frame_index)
CREATE OR REPLACE MACRO pca_top2_variance(action, frame_index) AS
    calibra_pca_top2_variance(list(action ORDER BY frame_index));  -- numpy: calibra.metrics.compute_pca_top2_variance
