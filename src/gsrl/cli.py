"""The ``gsrl`` command: ``train``, ``eval``, ``envs``, ``config``.

Bad input (unknown key, bad value, unknown env, malformed file) prints one line
``gsrl: error: ...`` to stderr and exits with code 2, without touching existing runs.
"""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Annotated

import typer

from gsrl.config import ConfigError

app = typer.Typer(add_completion=False, no_args_is_help=True, pretty_exceptions_enable=False,
                  help="Graph Structured Reinforcement Learning (GSRL) and baselines on SB3.")


def _fail(message: str) -> None:
    typer.echo(f"gsrl: error: {message}", err=True)
    raise typer.Exit(code=2)


@app.command()
def train(
    env: Annotated[str | None, typer.Option(help="environment id (see `gsrl envs`)")] = None,
    algo: Annotated[str | None, typer.Option(help="method: her")] = None,
    steps: Annotated[int | None, typer.Option(help="total env steps")] = None,
    seed: Annotated[int | None, typer.Option(help="random seed")] = None,
    out: Annotated[Path, typer.Option(help="parent directory of run directories")] = Path("runs"),
    run_dir: Annotated[Path | None, typer.Option(help="exact run directory (default: "
                                                 "OUT/{env}__{algo}__{seed}__{time})")] = None,
    config: Annotated[Path | None, typer.Option(help="YAML file of config keys")] = None,
    set_: Annotated[list[str] | None, typer.Option("--set", help="override: key=value "
                                                   "(repeatable; see `gsrl config`)")] = None,
    overwrite: Annotated[bool, typer.Option(help="replace an existing run directory")] = False,
    progress: Annotated[bool | None, typer.Option(help="progress bar")] = None,
) -> None:
    """Train one run and write its run directory (config, logs, checkpoint, summary, plot)."""
    from gsrl.config import build_config
    from gsrl.train import check_env_id, default_run_dir
    from gsrl.train import train as run_training

    try:
        cfg = build_config(config, set_ or [], env=env, algo=algo, steps=steps, seed=seed,
                           progress_bar=progress)
        check_env_id(cfg.env)
        target = run_dir if run_dir is not None else default_run_dir(cfg, out)
        typer.echo(f"gsrl: training {cfg.algo} on {cfg.env} for {cfg.steps} steps "
                   f"(seed {cfg.seed}) -> {target}")
        result = run_training(cfg, target, overwrite=overwrite)
    except ConfigError as exc:
        _fail(str(exc))
        return
    s = result.summary

    def fmt(value: float | None) -> str:
        return "n/a" if value is None else f"{value:.2f}"

    typer.echo(f"gsrl: done in {s['wall_clock_seconds']:.0f}s; final eval success "
               f"{fmt(s.get('final_success'))}, best {fmt(s.get('best_success'))}; "
               f"run directory {result.run_dir}")


@app.command("eval")
def eval_(
    run_dir: Annotated[Path, typer.Argument(help="a run directory written by `gsrl train`")],
    episodes: Annotated[int, typer.Option(help="evaluation episodes")] = 10,
    seed: Annotated[int | None, typer.Option(help="evaluation seed")] = None,
) -> None:
    """Load a run's checkpoint and print its success rate on the evaluation goal."""
    from gsrl.evaluate import evaluate_run

    try:
        result = evaluate_run(run_dir, episodes=episodes, seed=seed)
    except ConfigError as exc:
        _fail(str(exc))
        return
    typer.echo(f"success_rate {result.success_rate:.3f} over {result.episodes} episodes "
               f"(mean return {result.mean_return:.1f})")


@app.command()
def envs() -> None:
    """List the built-in environment ids, one line each."""
    from gsrl.envs.presets import PRESETS

    width = max(len(k) for k in PRESETS)
    for env_id, preset in PRESETS.items():
        typer.echo(f"{env_id:<{width}}  {preset.description}")


@app.command("config")
def config_keys() -> None:
    """List every config key with its default and help (for --set and config files)."""
    from gsrl.config import config_help

    rows = config_help()
    width = max(len(k) for k, _, _ in rows)
    for key, default, doc in rows:
        typer.echo(f"{key:<{width}}  {default:<20}  {doc}")


def main() -> None:
    """Console entry point."""
    try:
        app()
    except KeyboardInterrupt:  # pragma: no cover - interactive
        typer.echo("gsrl: interrupted", err=True)
        sys.exit(130)


if __name__ == "__main__":  # pragma: no cover
    main()
