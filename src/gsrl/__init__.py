"""gsrl: Graph Structured Reinforcement Learning (GSRL) on Stable-Baselines3.

Importing :mod:`gsrl` registers the built-in environments with Gymnasium.
"""

from gsrl import envs as envs

__version__ = "0.1.0"

__all__ = ["__version__", "envs"]
