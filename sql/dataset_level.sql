-- dataset_level: what only the whole dataset has, in one row: the episode length distribution,
-- short_episode_fraction (episodes under half the median length), trajectory_diversity (mean
-- nearest-neighbour distance of the standardised action signatures), the near-duplicates, and
-- failed_demo_fraction (episodes the source marks success = false; NULL where it records none).
CREATE OR REPLACE VIEW dataset_level AS
SELECT
    count(*) AS n_episodes,
    min(m.n_frames) AS length_min,
    quantile_cont(m.n_frames, 0.1) AS length_p10,
    median(m.n_frames) AS length_median,
    quantile_cont(m.n_frames, 0.9) AS length_p90,
    max(m.n_frames) AS length_max,
    avg((m.n_frames < 0.5 * (SELECT median(n_frames) FROM episode_metrics))::INT) AS short_episode_fraction,
    avg(n.nearest_distance) AS trajectory_diversity,
    (SELECT count(*) FROM near_duplicates) AS near_duplicate_pairs,
    (SELECT count(DISTINCT episode_b) FROM near_duplicates) / count(*) AS near_duplicate_fraction,
    (SELECT avg((NOT success)::INT) FROM episodes) AS failed_demo_fraction
FROM episode_metrics m LEFT JOIN episode_neighbours n USING (episode_index);
