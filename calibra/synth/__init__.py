"""Synthetic demonstrations: the demo dataset, and the data tests and benchmarks generate."""

from calibra.synth.arm import Episode, simulate_dataset
from calibra.synth.lerobot_writer import write_lerobot_v21

__all__ = ["Episode", "simulate_dataset", "write_lerobot_v21"]
