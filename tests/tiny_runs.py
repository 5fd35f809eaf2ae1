"""A tiny HER run on PointMaze-U and its progress.csv rows, for tests of backbone keys."""

from __future__ import annotations

import csv
from pathlib import Path

from gsrl.config import TrainConfig
from gsrl.train import train


def tiny_her_run(tmp_path: Path, name: str, **keys: object) -> list[dict[str, str]]:
    """Train HER 1200 steps (4 gradient steps of batch 32 per episode) with these config keys
    into ``tmp_path / name``; the rows of its progress.csv."""
    config = TrainConfig(env="PointMaze-U", algo="her", steps=1200, batch_size=32,
                         buffer_size=20_000, net_arch=(32, 32), gradient_steps=4,
                         learning_starts=200, eval_freq=1200, eval_episodes=1,
                         progress_bar=False, threads=1, **keys)  # type: ignore[arg-type]
    train(config, tmp_path / name, echo=False)
    with (tmp_path / name / "progress.csv").open() as f:
        return list(csv.DictReader(f))
