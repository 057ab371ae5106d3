-- Per episode, what the influence and entropy weightings read: how far its nearest neighbour is
-- (novelty), its contact density and its action entropy.
SELECT m.episode_index, n.nearest_distance, m.contact_density, m.action_entropy_bits_per_dim
FROM episode_metrics m
LEFT JOIN episode_neighbours n USING (episode_index);
