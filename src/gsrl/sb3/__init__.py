"""Glue to Stable-Baselines3 through its extension points (DESIGN.md §3)."""
