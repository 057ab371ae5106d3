-- episode_neighbours: each episode's RMS distance to its nearest other episode (standardised
-- action signatures); small means redundant, large means unusual.
CREATE OR REPLACE VIEW episode_neighbours AS
SELECT *
FROM read_parquet({{ folder | path_literal('episode_neighbours.parquet') }});
