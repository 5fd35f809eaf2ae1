"""The ``gsrl`` command: ``train``, ``eval``, ``envs``, ``config``, and for sweeps ``compare``,
``reproduce``, ``plot``, ``map``.

Bad input (unknown key, bad value, unknown env or algorithm, malformed file, bad seeds, a
CUDA device on a machine without one) prints one line ``gsrl: error: ...`` to stderr and exits
with code 2, without touching existing runs. In a sweep, a run whose configuration fails (e.g.
a bad ``--set-algo`` value) is recorded as failed and the others go on; ``compare`` then exits
with code 1.
"""

from __future__ import annotations

import importlib
import sys
from pathlib import Path
from typing import TYPE_CHECKING, Annotated, Any

import typer

from gsrl.config import ConfigError
from gsrl.final_model import TRUST_PICKLE_HELP

if TYPE_CHECKING:
    from gsrl.experiments.sweep import SweepResult

app = typer.Typer(add_completion=False, no_args_is_help=True, pretty_exceptions_enable=False,
                  help="Graph Structured Reinforcement Learning (GSRL) and baselines on SB3.")


def _fail(message: str) -> None:
    typer.echo(f"gsrl: error: {message}", err=True)
    raise typer.Exit(code=2)


@app.command()
def train(
    env: Annotated[str | None, typer.Option(help="environment id (see `gsrl envs`)")] = None,
    maze: Annotated[Path | None, typer.Option(help="your own maze file (# wall, . free, S, G) "
                                              "for --env PointMaze or GridMaze (-Far)")] = None,
    algo: Annotated[str | None, typer.Option(help="gsrl, her, cher, goalgan, map or mega")] = None,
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
    checkpoint_every: Annotated[int | None, typer.Option(
        help="env steps between checkpoints (default: the config's checkpoint_every; "
             "0: only on Ctrl-C/SIGTERM)")] = None,
    device: Annotated[str | None, typer.Option(
        help="torch device: auto (cuda when torch finds one, else cpu), cpu, cuda or cuda:N "
             "(default: the config's device, cpu); cuda without CUDA is an error")] = None,
    resume: Annotated[Path | None, typer.Option(
        help="continue the run in this directory from its newest checkpoint (its own "
             "config.yaml; only --steps, --checkpoint-every, --progress and --device may "
             "change)")] = None,
) -> None:
    """Train one run and write its run directory (config, logs, checkpoints, summary, plot).

    Ctrl-C or SIGTERM finish the current episode, write a checkpoint and stop (exit code
    130 / 143); `gsrl train --resume RUN_DIR` continues from there.
    """
    from gsrl.config import build_config
    from gsrl.run_dirs import check_env_id, check_run_dir, default_run_dir

    try:   # the checks that need no torch first: bad input is an error at once
        if resume is not None:
            given = {"--env": env, "--algo": algo, "--seed": seed, "--config": config,
                     "--run-dir": run_dir, "--set": set_ or None, "--maze": maze}
            clash = [name for name, value in given.items() if value is not None]
            if clash or overwrite:
                raise ConfigError(f"--resume continues a run with its own config.yaml; drop "
                                  f"{', '.join(clash + (['--overwrite'] if overwrite else []))}")
            saved = resume / "config.yaml"
            if not saved.is_file():
                raise ConfigError(f"{str(resume)!r} is not a run directory (no config.yaml)")
            cfg = build_config(saved, [], record=True, steps=steps, progress_bar=progress,
                               checkpoint_every=checkpoint_every, device=device)
            target = resume
            started = (f"gsrl: resuming {cfg.algo} on {cfg.env} (seed {cfg.seed}) up to "
                       f"{cfg.steps} steps -> {target}")
        else:
            cfg = build_config(config, set_ or [], env=env, algo=algo, steps=steps, seed=seed,
                               progress_bar=progress, checkpoint_every=checkpoint_every,
                               maze=None if maze is None else str(maze), device=device)
            check_env_id(cfg.env)
            target = run_dir if run_dir is not None else default_run_dir(cfg, out)
            started = (f"gsrl: training {cfg.algo} on {cfg.env} for {cfg.steps} steps "
                       f"(seed {cfg.seed}) -> {target}")
            check_run_dir(target, overwrite=overwrite)
    except ConfigError as exc:
        _fail(str(exc))
        return
    from gsrl.train import RunStopped
    from gsrl.train import train as run_training

    try:
        # announced once the run directory, the checkpoint and the agent are known to be
        # good: bad input gives the one error line only
        result = run_training(cfg, target, overwrite=overwrite, resume=resume is not None,
                              announce=lambda: typer.echo(started))
    except ConfigError as exc:
        _fail(str(exc))
        return
    except RunStopped as exc:
        typer.echo(f"gsrl: {exc}", err=True)
        raise typer.Exit(code=exc.exit_code) from None
    s = result.summary

    def fmt(value: float | None) -> str:
        return "n/a" if value is None else f"{value:.2f}"

    typer.echo(f"gsrl: done in {s['wall_clock_seconds']:.0f}s; final eval success "
               f"{fmt(s.get('final_success'))}, best {fmt(s.get('best_success'))}; "
               f"run directory {result.run_dir}")
    for line in run_outputs(result.run_dir):
        typer.echo(f"  {line}")


def run_outputs(run_dir: Path) -> list[str]:
    """Where a finished run's pictures and logs are, one line each, for the files it holds:
    the learning curve (and its data), the map snapshots (and how to draw them), TensorBoard.

    :param run_dir: a run directory written by `gsrl train`
    """
    lines = []
    curve, progress = run_dir / "learning_curve.png", run_dir / "progress.csv"
    if curve.is_file():
        lines.append(f"learning curve: {curve} (data: {progress})")
    elif progress.is_file():
        lines.append(f"training log: {progress}")
    snaps = sorted((run_dir / "maps").glob("episode_*.npz"))
    if snaps:
        episodes = ", ".join(str(int(p.stem.partition("_")[2])) for p in snaps)
        lines.append(f"maps: {run_dir / 'maps'} (after episodes {episodes}); draw them "
                     f"with: {_tool('gsrl')} map {run_dir}")
    if any(run_dir.glob("events.out.tfevents.*")):
        lines.append(f"TensorBoard: {_tool('tensorboard')} --logdir {run_dir}")
    return lines


def _tool(name: str) -> str:
    """How to call a console script of this Python's environment from here (``make train``
    does not activate the venv): ``.venv/bin/gsrl`` when it is there, else ``name``."""
    path = Path(sys.executable).parent / name
    if not path.is_file():
        return name
    try:
        return str(path.relative_to(Path.cwd()))
    except ValueError:
        return str(path)


@app.command("eval")
def eval_(
    run_dir: Annotated[Path, typer.Argument(help="a run directory written by `gsrl train`")],
    episodes: Annotated[int | None, typer.Option(help="evaluation episodes (default 10; 1 "
                                                 "with --video)", show_default=False)] = None,
    seed: Annotated[int | None, typer.Option(help="evaluation seed")] = None,
    video: Annotated[Path | None, typer.Option(help="record the episodes to this .mp4 (needs "
                                               "the video extra) or .gif file")] = None,
    fps: Annotated[float | None, typer.Option(help="video frames per second (default: the "
                                              "env's render_fps)", show_default=False)] = None,
    overlay: Annotated[str | None, typer.Option(help="'graph': draw the run's final graph and "
                                                "boundary under the maze (point and grid "
                                                "mazes)")] = None,
    policy_only: Annotated[bool, typer.Option("--policy-only", help="evaluate the policy "
                                              "alone, without the run's test-time planning "
                                              "(map.eval_planner, gsrl.eval_waypoints)")
                           ] = False,
    trust_pickle: Annotated[bool, typer.Option("--trust-pickle", help=TRUST_PICKLE_HELP)] = False,
    checkpoint: Annotated[bool, typer.Option("--checkpoint", help="evaluate the run's newest "
                                             "checkpoint instead of its final model (a run "
                                             "still training, or stopped)")] = False,
    checkpoints: Annotated[bool, typer.Option("--checkpoints", help="evaluate each checkpoint "
                                              "the run keeps, oldest first, one line each "
                                              "(its networks, normaliser and graph): the "
                                              "learning curve under these test-time keys; "
                                              "checkpoint_keep says how many a run keeps")
                           ] = False,
    set_: Annotated[list[str] | None, typer.Option("--set", help="KEY=VALUE of a test-time "
                                                   "key, evaluated instead of the run's: "
                                                   "gsrl.eval_waypoints, "
                                                   "gsrl.eval_waypoint_patience, "
                                                   "gsrl.eval_waypoint_hops, "
                                                   "gsrl.eval_route_clearance, "
                                                   "gsrl.eval_route_clearance_radius, "
                                                   "gsrl.eval_waypoint_reach, "
                                                   "map.eval_planner, eval_episode_steps "
                                                   "(repeatable)")] = None,
) -> None:
    """Load a run's checkpoint and print its success rate on the evaluation goal; with --video,
    record those episodes (one frame after the reset and one after every step)."""
    from gsrl.config.loading import parse_set_options

    try:
        test_time = parse_set_options(set_ or [])
    except ConfigError as exc:
        _fail(str(exc))
        return
    if checkpoints:
        _eval_checkpoints(run_dir, 10 if episodes is None else episodes, seed, not policy_only,
                          test_time, video is not None or checkpoint)
        return
    if video is None:
        from gsrl.evaluate import evaluate_run

        if fps is not None or overlay is not None:
            _fail(f"{'--fps' if fps is not None else '--overlay'} needs --video FILE")
        try:
            result = evaluate_run(run_dir, episodes=10 if episodes is None else episodes,
                                  seed=seed, plan=not policy_only, trust_pickle=trust_pickle,
                                  test_time=test_time, checkpoint=checkpoint)
        except ConfigError as exc:
            _fail(str(exc))
            return
        typer.echo(_success_line(result))
        return
    from gsrl.video import record_video

    try:
        clip = record_video(run_dir, video, episodes=1 if episodes is None else episodes,
                            fps=fps, seed=seed, overlay=overlay, plan=not policy_only,
                            trust_pickle=trust_pickle, test_time=test_time,
                            checkpoint=checkpoint)
    except ConfigError as exc:
        _fail(str(exc))
        return
    n = len(clip.episode_lengths)
    typer.echo(f"success_rate {float(sum(clip.successes)) / n:.3f} over {n} episodes "
               f"(lengths {', '.join(str(t) for t in clip.episode_lengths)})")
    h, w = clip.frame_size
    drawn = f"; graph from {clip.overlay_source}" if clip.overlay_source else ""
    typer.echo(f"video: {clip.path} ({clip.frames} frames, {w}x{h}, {clip.fps:g} fps{drawn})")


def _eval_checkpoints(run_dir: Path, episodes: int, seed: int | None, plan: bool,
                      test_time: dict[str, Any], conflict: bool) -> None:
    """``gsrl eval --checkpoints``: one line per kept checkpoint, oldest first."""
    from gsrl.evaluate import evaluate_run, run_checkpoints

    if conflict:
        _fail("--checkpoints evaluates every checkpoint; it takes neither --checkpoint nor "
              "--video")
    kept = run_checkpoints(run_dir)
    if not kept:
        _fail(f"{str(run_dir)!r} keeps no checkpoint (train with checkpoint_every > 0)")
    for step, path in kept:
        try:
            result = evaluate_run(run_dir, episodes=episodes, seed=seed, plan=plan,
                                  test_time=test_time, checkpoint=path)
        except ConfigError as exc:
            _fail(str(exc))
            return
        typer.echo(f"step {step}: {_success_line(result)}")


def _success_line(result: Any) -> str:
    """What ``gsrl eval`` prints of an :class:`~gsrl.evaluate.EvalResult`."""
    return (f"success_rate {result.success_rate:.3f} over {result.episodes} episodes "
            f"(mean return {result.mean_return:.1f})")


@app.command()
def envs(
    env_id: Annotated[str | None, typer.Argument(
        help="show this env's training recipes key by key (default and paper)")] = None,
    maze: Annotated[Path | None, typer.Option(help="check your own maze file: print it and "
                                              "its shortest path")] = None,
) -> None:
    """List the built-in environment ids, one line each with the recipe they train with and its
    measured result (the MuJoCo tasks with the mujoco extra; `gsrl train --env` also takes any
    other Gymnasium-Robotics GoalEnv id, e.g. FetchReach-v4). With ENV_ID: that env's recipes,
    every key. With --maze: the maze as gsrl reads it, its shortest path and its env ids."""
    from gsrl.envs.presets import available_presets
    from gsrl.envs.recipes import FAMILIES

    if maze is not None:
        from gsrl.envs.custom_maze import MazeError, describe_maze

        try:
            lines = describe_maze(maze)
        except MazeError as exc:
            _fail(str(exc))
            return
        for line in lines:
            typer.echo(line)
        return
    if env_id is not None:
        for line in _recipe_lines(env_id):
            typer.echo(line)
        return
    presets = available_presets()
    width = max(len(k) for k in presets)
    for name, preset in presets.items():
        typer.echo(f"{name:<{width}}  {preset.description}")
    typer.echo("")
    typer.echo("recipes (`gsrl envs ENV_ID` shows one key by key; --set recipe=paper: the "
               "paper's App. F.3):")
    for family in FAMILIES.values():
        users = [n for n, p in presets.items() if p.recipe == family.name]
        if users or family.name == "generic":
            who = f"{len(users)} envs" if len(users) > 3 else ", ".join(users) or "other ids"
            typer.echo(f"  {family.name} ({who}): {family.result}")


def _recipe_lines(env_id: str) -> list[str]:
    """The rows of ``gsrl envs ENV_ID``: each recipe key with its default and paper values."""
    from gsrl.config import build_config
    from gsrl.envs.recipes import FAMILIES, RECIPE_KEYS

    try:
        default = build_config(env=env_id)
        paper = build_config(env=env_id, recipe="paper")
    except ConfigError as exc:
        _fail(str(exc))
        return []
    from gsrl.resolve import env_preset

    family = FAMILIES[env_preset(default).recipe]
    rows = [(key, getattr(default, key), getattr(paper, key)) for key in RECIPE_KEYS]
    # the family's keys of the default GSRL method, under either recipe
    rows += [(f"gsrl.{key}", getattr(default.gsrl, key), getattr(paper.gsrl, key))
             for key in family.gsrl]
    width = max(22, *(len(k) + 2 for k, _, _ in rows))
    lines = [f"{default.env}: recipe {family.name}; {family.result}",
             f"  {'key':<{width}}{'default':>12}{'paper':>12}"]
    lines += [f"  {key:<{width}}{a!s:>12}{b!s:>12}" for key, a, b in rows]
    return lines


def config_header() -> list[str]:
    """The lines ``gsrl config`` prints above its table: what the default GSRL is (the paper's
    algorithm plus the beyond-the-paper keys of ``gsrl.method=default``, listed from
    :data:`gsrl.config.METHODS` where they differ from the ``paper`` method), and where the keys
    shown as ``(recipe)`` come from."""
    import textwrap

    from gsrl.config import METHODS

    def shown(value: object) -> str:
        return str(value).lower() if isinstance(value, bool) else str(value)

    default, paper = METHODS["default"], METHODS["paper"]
    beyond = [f"gsrl.{key}={shown(value)}" for key, value in default.items()
              if key in paper and paper[key] != value]
    text = ("The default GSRL (--algo gsrl, gsrl.method=default) is the paper's algorithm "
            "(Sec. 3, UNCERT3 groups) plus the mechanisms beyond the paper (the deep route "
            f"along the graph): {', '.join(beyond)}. gsrl.method=paper is the paper's "
            "algorithm alone (these keys at the paper's values); gsrl.variant names the "
            "paper's ablation settings, on either method. Keys shown as (recipe) come from the "
            "env's recipe: `gsrl envs ENV` shows them.")
    return textwrap.wrap(text, width=100, break_on_hyphens=False)


@app.command("config")
def config_keys() -> None:
    """List every config key with its default and help (for --set and config files), under a
    header saying what the default GSRL is."""
    from gsrl.config import config_help

    for line in config_header():
        typer.echo(line)
    typer.echo("")
    rows = config_help()
    width = max(len(k) for k, _, _ in rows)
    for key, default, doc in rows:
        typer.echo(f"{key:<{width}}  {default:<20}  {doc}")


def _exit_for(result: SweepResult) -> None:
    if result.held:
        typer.echo(f"gsrl: {len(result.held)} of {result.total} runs are held by another "
                   "process and were not run here; re-run the same command once it has "
                   "ended", err=True)
    if result.failed:
        typer.echo(f"gsrl: {len(result.failed)} of {result.total} runs failed; their errors are "
                   f"in {result.out}/runs/<run>/error.txt and {result.out}/summary.md", err=True)
        raise typer.Exit(code=1)
    if result.stopped:   # SIGINT/SIGTERM: the exit code of a stopped `gsrl train`
        typer.echo(f"gsrl: {len(result.stopped)} of {result.total} runs stopped after a "
                   "checkpoint; re-run the same command to resume them", err=True)
        raise typer.Exit(code=128 + next(iter(result.stopped.values())))
    if result.held:
        raise typer.Exit(code=1)


_SEEDS_HELP = "a count N (seeds 0 .. N-1), a list 10,11,12 or a range 0-4"
"""The ``--seeds`` of compare and reproduce (:func:`gsrl.experiments.specs.parse_seeds`)."""

# the Ray options of compare and reproduce
_STORAGE = typer.Option(help="--backend ray: a path or URI every node can reach (a shared "
                        "path, file://, s3://, gs://, ... any pyarrow filesystem); runs "
                        "checkpoint there and a retried or re-run task resumes from there")
_MAX_RETRIES = typer.Option(help="--backend ray: retries of a task whose worker or node died")


@app.command()
def compare(
    envs: Annotated[str, typer.Option(help="comma-separated env ids")],
    algos: Annotated[str, typer.Option(help="comma-separated algorithm labels: NAME or "
                                       "NAME[TAG] (a variant; its overrides via --set-algo)")],
    out: Annotated[Path, typer.Option(help="sweep directory (re-run the same command there "
                                      "to resume)")],
    seeds: Annotated[str, typer.Option(metavar="SEEDS", help=_SEEDS_HELP + " per env and "
                                       "algorithm")] = "3",
    steps: Annotated[int | None, typer.Option(help="env steps per run (default: the "
                                              "config's)")] = None,
    config: Annotated[Path | None, typer.Option(help="YAML file of config keys")] = None,
    set_: Annotated[list[str] | None, typer.Option("--set", help="override for every run: "
                                                   "key=value (repeatable)")] = None,
    set_algo: Annotated[list[str] | None, typer.Option(
        "--set-algo", help="override for one algorithm label or method: ALGO:key=value, e.g. "
                           "gsrl[NEIGH3]:gsrl.variant=NEIGH3 (repeatable)")] = None,
    backend: Annotated[str, typer.Option(help="local (process pool) or ray")] = "local",
    address: Annotated[str | None, typer.Option(help="Ray cluster address (default: start a "
                                                "local Ray)")] = None,
    workers: Annotated[int | None, typer.Option(help="parallel runs (default: the number of "
                                                "cores)")] = None,
    maze: Annotated[Path | None, typer.Option(help="your own maze file for the envs PointMaze, "
                                              "GridMaze (-Far): --set maze=FILE, checked "
                                              "first")] = None,
    storage: Annotated[str | None, _STORAGE] = None,
    max_retries: Annotated[int, _MAX_RETRIES] = 3,
) -> None:
    """Run algorithms x seeds x envs (resumable) and write summary.csv, summary.md and plots."""
    from gsrl.experiments.specs import parse_seeds, split_list
    from gsrl.experiments.sweep import compare as run_compare

    try:
        seed_list = parse_seeds(seeds)
        if maze is not None:   # a bad maze or env stops the sweep before anything is written
            from gsrl.config import TrainConfig, register_maze, resolve_maze

            for env_id in split_list(envs):   # registering checks the maze for the family
                register_maze(resolve_maze(TrainConfig(env=env_id, maze=str(maze))).validate())
            set_ = [*(set_ or []), f"maze={maze}"]
        result = run_compare(split_list(envs), split_list(algos), seed_list, out, steps=steps,
                             sets=set_ or [], algo_sets=set_algo or [], config_file=config,
                             backend=backend, workers=workers, address=address,
                             storage=storage, max_retries=max_retries)
    except ConfigError as exc:
        _fail(str(exc))
        return
    _exit_for(result)


@app.command()
def reproduce(
    name: Annotated[str | None, typer.Argument(
        help="experiment: fig6a-h, table1, related, f5, hard, ablation "
             "(--list)")] = None,
    full: Annotated[bool, typer.Option(help="the paper's budgets and 10 seeds")] = False,
    out: Annotated[Path | None, typer.Option(help="sweep directory (default: "
                                             "runs/reproduce/NAME[-full])")] = None,
    backend: Annotated[str, typer.Option(help="local (process pool) or ray")] = "local",
    address: Annotated[str | None, typer.Option(help="Ray cluster address")] = None,
    workers: Annotated[int | None, typer.Option(help="parallel runs (default: the number of "
                                                "cores)")] = None,
    seeds: Annotated[str | None, typer.Option(metavar="SEEDS", help=_SEEDS_HELP + "; "
                                              "overrides the preset's")] = None,
    steps: Annotated[int | None, typer.Option(help="override the preset's env steps")] = None,
    config: Annotated[Path | None, typer.Option(help="YAML file of config keys for every run "
                                                "(e.g. examples/configs/paper.yaml)")] = None,
    set_: Annotated[list[str] | None, typer.Option("--set", help="override for every run: "
                                                   "key=value (repeatable), e.g. "
                                                   "recipe=paper")] = None,
    list_: Annotated[bool, typer.Option("--list", help="list the experiments")] = False,
    storage: Annotated[str | None, _STORAGE] = None,
    max_retries: Annotated[int, _MAX_RETRIES] = 3,
) -> None:
    """Run one of the paper's experiments as a sweep (resumable; see --list)."""
    from gsrl.experiments.paper import reproduce as run_reproduce
    from gsrl.experiments.presets import REPRODUCE

    if list_ or name is None:
        if name is None and not list_:
            _fail(f"give an experiment name; choose one of: {', '.join(REPRODUCE)}")
        width = max(len(k) for k in REPRODUCE)
        for key, preset in REPRODUCE.items():
            full_steps = preset.full_steps or "the recipe's"
            typer.echo(f"{key:<{width}}  {preset.what}\n{'':<{width}}  default: {preset.budget}; "
                       f"--full: {preset.full_seeds} seeds x {full_steps} steps"
                       + (f" ({preset.full_budget})" if preset.full_budget else ""))
        return
    if config is not None and not config.is_file():
        _fail(f"config file {str(config)!r} does not exist")
    from gsrl.experiments.specs import parse_seeds

    try:
        seed_list = None if seeds is None else parse_seeds(seeds)
        result = run_reproduce(name, full=full, out=out, backend=backend, workers=workers,
                               address=address, seeds=seed_list, steps=steps, storage=storage,
                               max_retries=max_retries, config_file=config, sets=set_ or [])
    except ConfigError as exc:
        _fail(str(exc))
        return
    _exit_for(result)


@app.command()
def plot(
    sweep_dir: Annotated[Path, typer.Argument(help="a sweep directory (gsrl compare --out)")],
) -> None:
    """Redraw a sweep's tables and pictures from its logged files."""
    from gsrl.experiments.sweep import write_outputs

    if not (sweep_dir / "runs").is_dir():
        _fail(f"{str(sweep_dir)!r} is not a sweep directory (no runs/ inside)")
    md, plots = write_outputs(sweep_dir)
    if md is None or not plots:
        raise typer.Exit(code=1)


@app.command("map")
def map_(
    run_dir: Annotated[Path, typer.Argument(help="a run directory with maps/*.npz")],
    episodes: Annotated[str | None, typer.Option(help="comma-separated episodes, e.g. "
                                                 "10,50,100 (default: every snapshot)")] = None,
) -> None:
    """Draw the map (Fig. 8 style) of a run at the saved episodes: RUN_DIR/maps/*.png."""
    from gsrl.plotting import plot_run_maps

    chosen: list[int] | None = None
    if episodes is not None:
        try:
            chosen = [int(e) for e in episodes.replace(" ", "").split(",") if e]
        except ValueError:
            _fail(f"--episodes {episodes!r}: expected comma-separated integers")
    if not (run_dir / "maps").is_dir():
        _fail(f"{str(run_dir)!r} has no maps/ directory (map snapshots are saved at "
              "map_episodes by runs with a graph)")
    try:
        paths = plot_run_maps(run_dir, chosen)
    except FileNotFoundError as exc:
        _fail(str(exc))
        return
    if not paths:
        _fail(f"no map snapshots in {str(run_dir / 'maps')!r}")
    for path in paths:
        typer.echo(str(path))


def _usage_error_class() -> Any:
    """click's UsageError: vendored by newer typer (``typer._click``), else click's own."""
    for module in ("typer._click.exceptions", "click.exceptions"):
        try:
            return importlib.import_module(module).UsageError
        except ImportError:  # pragma: no cover - depends on the typer release
            continue
    raise ImportError("neither typer._click nor click provides UsageError")  # pragma: no cover


def main() -> None:
    """Console entry point: usage errors (bad flag, bad option value) are one line, exit 2."""
    usage_error = _usage_error_class()
    try:
        code = app(standalone_mode=False)
    except usage_error as exc:
        message = " ".join(exc.format_message().split())
        if message:  # empty for a bare `gsrl`, whose help is already printed
            where = exc.ctx.command_path if exc.ctx is not None else "gsrl"
            typer.echo(f"gsrl: error: {message} (see '{where} --help')", err=True)
        sys.exit(2)
    except (KeyboardInterrupt, typer.Abort):  # pragma: no cover - interactive
        typer.echo("gsrl: interrupted", err=True)
        sys.exit(130)
    sys.exit(code if isinstance(code, int) else 0)


if __name__ == "__main__":  # pragma: no cover
    main()
