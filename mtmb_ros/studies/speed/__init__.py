"""The speed and robustness benches: ``episodes`` (the seeded episodes of the episode-cost benches)."""
