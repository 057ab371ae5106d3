-- name: sparc
-- version: 1
-- analyzer: smoothness
-- grain: episode
-- unit: dimensionless arc length
-- better: higher
-- needs: frames(timestamp, action, frame_index)
-- description: Spectral arc length of the action speed profile (padding 4, cut-off 10 Hz or Nyquist, amplitude threshold 0.05). Negative; nearer zero is smoother.
-- citation: Balasubramanian, Melendez-Calderon & Burdet 2012, IEEE TBME 59(8); check value -1.41403 (siva82kb/smoothness)
-- negligible: 0.1
-- usage: sparc(timestamp, action, frame_index)
CREATE OR REPLACE MACRO sparc(timestamp, action, frame_index) AS
    calibra_sparc(list(timestamp ORDER BY frame_index), list(action ORDER BY frame_index));  -- irregular timestamps are summarised by their median rate
