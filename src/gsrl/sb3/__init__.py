"""Glue to Stable-Baselines3 through its extension points (docs/design.md, "The packages")."""
