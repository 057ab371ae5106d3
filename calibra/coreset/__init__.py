"""Coreset selection as queries: a quality filter over episode_metrics, then a selection strategy
over the episode_features view (``calibra prune``)."""
