"""Videos of a saved run's evaluation episodes: ``gsrl eval RUN_DIR --video out.mp4``.

The run's final model (``model/``, read without pickle: :mod:`gsrl.final_model`) plays its
evaluation episodes exactly as ``gsrl eval`` plays them (:func:`gsrl.evaluate.load_run`: same
env, seed, normaliser, MAP planner), with the env built with ``render_mode="rgb_array"``.
Frames come from the env's own renders:

- the point and grid mazes draw the walls, the evaluation goal (red disk) and the agent (blue
  disk); gsrl renders them at ``VIDEO_PIXELS`` px on their longer side (at least the envs'
  12 px per unit);
- the MuJoCo tasks (AntMaze, FetchPush) draw their target site; they render offscreen through
  ``MUJOCO_GL=egl`` (set by :mod:`gsrl.envs.robotics` without a display; ``osmesa`` when only
  OSMesa is installed).

**Frame rule.** An episode of ``T`` steps gives ``T + 1`` frames: the state after the reset,
then the state after every step, the last one included (success is judged there). Below each
frame a caption strip says ``episode k/N  step t/T_max`` and, on an episode's last frame,
whether it reached the goal. The caption also keeps consecutive frames distinct, so a GIF
writer (Pillow merges identical consecutive frames) keeps every frame. Frames are padded to
an even width and height (white), as H.264's ``yuv420p`` needs.

**Writers.** ``.mp4``: imageio with its ffmpeg plugin (``imageio-ffmpeg`` ships an ffmpeg
binary; the ``video`` extra), streamed to disk. ``.gif``: Pillow (installed with matplotlib),
which keeps every frame in memory (one byte per pixel) until the end and stores delays in
hundredths of a second; use ``.mp4`` for long videos. Files are written under a temporary name
and moved into place at the end, so a failed run leaves no partial video.

**Graph overlay** (``--overlay graph``, the point and grid mazes only): the run's final graph
(the newest checkpoint's graph feed, which ``gsrl train`` writes when a run ends; else the
newest ``maps/episode_*.npz`` snapshot) is drawn under the maze elements, on free space only:
edges as thin grey lines, nodes coloured by certainty (viridis, 0 .. ``|A|``), boundary nodes
ringed in red. Walls, goal and agent are drawn over it unchanged.
"""

from __future__ import annotations

import math
import os
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

from gsrl.config import ConfigError

__all__ = ["OVERLAYS", "VIDEO_FORMATS", "VIDEO_PIXELS", "VideoResult", "check_video_path",
           "graph_layer", "graph_snapshot", "record_video", "video_render_kwargs"]

VIDEO_FORMATS = (".mp4", ".gif")
OVERLAYS = ("graph",)
VIDEO_PIXELS = 360
"""Longer side, in pixels, at which the point and grid mazes are rendered for a video."""

_VIDEO_EXTRA = "pip install 'gsrl[video]'"
_FREE = np.array([255, 255, 255], dtype=np.uint8)   # the mazes' free space (envs/_common)
_CAPTION_INK = (30, 30, 30)
_SUCCESS_INK = (20, 130, 40)
_FAILURE_INK = (190, 30, 30)
_MAZE_ENTRY_POINTS = ("gsrl.envs.point_maze:PointMazeEnv", "gsrl.envs.grid_maze:GridMazeEnv")


@dataclass
class VideoResult:
    """What :func:`record_video` wrote.

    :ivar path: the video file
    :ivar episode_lengths: steps of each recorded episode
    :ivar successes: success at each episode's last step (the real target)
    :ivar frames: frames written: ``sum(T + 1)`` over the episodes
    :ivar frame_size: ``(height, width)`` of every frame, caption included
    :ivar fps: frames per second
    :ivar overlay_source: where the overlaid graph came from (``None``: no overlay)
    """

    path: Path
    episode_lengths: list[int]
    successes: list[float]
    frames: int
    frame_size: tuple[int, int]
    fps: float
    overlay_source: str | None = None


# ------------------------------------------------------------------------------ input checks

def check_video_path(path: str | Path) -> Path:
    """Check the output path and that its writer is installed, before any work is done.

    :raises ConfigError: unknown extension, a directory, or ``.mp4`` without the video extra
    """
    out = Path(path)
    suffix = out.suffix.lower()
    if out.is_dir():
        raise ConfigError(f"--video {str(out)!r} is a directory; give a file name ending in "
                          f"{' or '.join(VIDEO_FORMATS)}")
    if suffix not in VIDEO_FORMATS:
        shown = f"extension {suffix!r}" if suffix else "no extension"
        raise ConfigError(f"--video {str(out)!r}: {shown}; the video formats are "
                          f"{', '.join(VIDEO_FORMATS)}")
    if suffix == ".mp4":
        _ffmpeg_writer_module()
    return out


def _ffmpeg_writer_module() -> Any:
    """``imageio.v2`` with a working ffmpeg binary (imageio-ffmpeg's).

    :raises ConfigError: naming the video extra
    """
    try:
        import imageio.v2 as iio
        import imageio_ffmpeg
    except ImportError:
        raise ConfigError(f"writing .mp4 needs the video extra: {_VIDEO_EXTRA}") from None
    try:
        imageio_ffmpeg.get_ffmpeg_exe()
    except RuntimeError as exc:
        raise ConfigError(f"imageio-ffmpeg finds no ffmpeg binary ({exc}); reinstall the video "
                          f"extra: {_VIDEO_EXTRA}") from None
    return iio


# ------------------------------------------------------------------------------ writers

class _Mp4Writer:
    """H.264 (``yuv420p``) through imageio's ffmpeg plugin, frames streamed to ffmpeg."""

    def __init__(self, path: Path, fps: float):
        iio = _ffmpeg_writer_module()
        # macro_block_size=2: frames are already even-sized, so ffmpeg never rescales them
        self._writer = iio.get_writer(path, format="FFMPEG", mode="I", fps=fps,
                                      codec="libx264", pixelformat="yuv420p", quality=8,
                                      macro_block_size=2)

    def append(self, frame: np.ndarray) -> None:
        self._writer.append_data(frame)

    def close(self) -> None:
        self._writer.close()


class _GifWriter:
    """Animated GIF through Pillow: palette frames kept in memory, written on ``close``."""

    def __init__(self, path: Path, fps: float):
        self.path = path
        self.duration_ms = max(round(1000.0 / fps), 10)
        self._frames: list[Any] = []

    def append(self, frame: np.ndarray) -> None:
        from PIL import Image

        self._frames.append(Image.fromarray(frame).quantize(
            colors=256, method=Image.Quantize.FASTOCTREE, dither=Image.Dither.NONE))

    def close(self) -> None:
        if not self._frames:
            return
        first, *rest = self._frames
        first.save(self.path, format="GIF", save_all=True, append_images=rest,
                   duration=self.duration_ms, loop=0, optimize=True)
        self._frames = []


def _open_writer(path: Path, fps: float) -> _Mp4Writer | _GifWriter:
    if path.suffix.lower() == ".mp4":
        return _Mp4Writer(path, fps)
    return _GifWriter(path, fps)


# ------------------------------------------------------------------------------ frames

def _caption_font(size: int) -> Any:
    from PIL import ImageFont

    try:
        return ImageFont.load_default(size=size)
    except (TypeError, ImportError, OSError):  # pragma: no cover - Pillow without FreeType
        return ImageFont.load_default()


class _Framer:
    """Turns a render into a video frame: overlay under the maze, caption strip, even size.

    :param overlay_for: builds the overlay for the render's ``(H, W)`` at the first frame
    """

    def __init__(self, overlay_for: Callable[[tuple[int, int]], Callable[[np.ndarray],
                                                                        np.ndarray]] | None):
        self.overlay_for = overlay_for
        self.overlay: Callable[[np.ndarray], np.ndarray] | None = None
        self._font: Any = None
        self.size: tuple[int, int] | None = None

    def __call__(self, render: np.ndarray, text: str, verdict: str | None,
                 verdict_ok: bool) -> np.ndarray:
        from PIL import Image, ImageDraw

        img = np.ascontiguousarray(np.asarray(render, dtype=np.uint8)[..., :3])
        if self.overlay is None and self.overlay_for is not None:
            self.overlay = self.overlay_for((img.shape[0], img.shape[1]))
        if self.overlay is not None:
            img = self.overlay(img)
        h, w = img.shape[:2]
        strip = max(18, round(w / 20))
        strip += (h + strip) % 2
        out = np.full((h + strip, w + w % 2, 3), 255, dtype=np.uint8)
        out[:h, :w] = img
        out[h] = 190   # a grey line between the render and the caption
        if self._font is None:
            self._font = _caption_font(max(10, strip - 6))
        canvas = Image.fromarray(out)
        draw = ImageDraw.Draw(canvas)
        x, y = 4.0, h + 2.0
        draw.text((x, y), text, fill=_CAPTION_INK, font=self._font)
        if verdict is not None:
            x += draw.textlength(text + "  ", font=self._font)
            draw.text((x, y), verdict, fill=_SUCCESS_INK if verdict_ok else _FAILURE_INK,
                      font=self._font)
        frame = np.asarray(canvas)
        if self.size is None:
            self.size = (frame.shape[0], frame.shape[1])
        elif self.size != (frame.shape[0], frame.shape[1]):
            raise RuntimeError(f"the env rendered frames of two sizes: {self.size} then "
                               f"{frame.shape[:2]}")
        return frame


@dataclass
class _Recording:
    """Episode bookkeeping shared by the recorder wrapper and :func:`record_video`."""

    episodes: int
    max_steps: int | None
    write: Callable[[np.ndarray], None]
    framer: _Framer
    lengths: list[int] = field(default_factory=list)
    successes: list[float] = field(default_factory=list)
    frames: int = 0
    step: int = 0

    @property
    def done(self) -> bool:
        return len(self.lengths) >= self.episodes

    def frame(self, render: np.ndarray | None, last: bool, success: float) -> None:
        if self.done:   # the VecEnv's automatic reset after the last episode
            return
        if render is None:
            raise RuntimeError("the env's render() returned None (no rgb_array render mode)")
        total = f"/{self.max_steps}" if self.max_steps else ""
        text = f"episode {len(self.lengths) + 1}/{self.episodes}  step {self.step}{total}"
        verdict = ("success" if success > 0.5 else "no success") if last else None
        self.write(self.framer(render, text, verdict, success > 0.5))
        self.frames += 1
        if last:
            self.lengths.append(self.step)
            self.successes.append(success)


class _RenderFailed(RuntimeError):
    """The env's ``render()`` raised (e.g. MuJoCo without a working offscreen GL)."""


class _FrameRecorder(gym.Wrapper):
    """Renders after every reset and step and hands the frames to a :class:`_Recording`."""

    def __init__(self, env: gym.Env, recording: _Recording):
        super().__init__(env)
        self.recording = recording

    def _render(self) -> np.ndarray | None:
        if self.recording.done:
            return None
        try:
            return self.env.render()  # type: ignore[return-value]
        except Exception as exc:   # any render failure: reported as one line by record_video
            raise _RenderFailed(" ".join(str(exc).split()) or type(exc).__name__) from exc

    def reset(self, **kwargs: Any) -> Any:
        obs, info = self.env.reset(**kwargs)
        self.recording.step = 0
        self.recording.frame(self._render(), last=False, success=0.0)
        return obs, info

    def step(self, action: Any) -> Any:
        obs, reward, terminated, truncated, info = self.env.step(action)
        self.recording.step += 1
        success = float(info.get("is_success", info.get("success", 0.0)))
        self.recording.frame(self._render(), last=bool(terminated or truncated),
                             success=success)
        return obs, reward, terminated, truncated, info


# ------------------------------------------------------------------------------ graph overlay

def graph_snapshot(run_dir: str | Path, env_id: str) -> tuple[dict[str, np.ndarray], str]:
    """The run's final graph as map-snapshot arrays (:mod:`gsrl.sb3.map_callback`).

    From the newest checkpoint's graph feed (written when a run ends), else the newest
    ``maps/episode_*.npz``. Groups and goals are not restored (the proposer is not rebuilt).

    :return: ``(arrays, where they came from)``
    :raises ConfigError: the run keeps no graph
    """
    from gsrl.sb3.checkpoint import CheckpointError, find_checkpoint, list_checkpoints
    from gsrl.sb3.map_callback import map_arrays

    run = Path(run_dir)
    if list_checkpoints(run):
        try:
            ckpt = find_checkpoint(run)
        except CheckpointError:
            ckpt = None
        if ckpt is not None:
            try:
                feed = _restore_feed(ckpt.state["episode"], ckpt.arrays)
            finally:
                ckpt.close()
            if feed is not None:
                return (map_arrays(feed, None, env_id, feed.episodes),
                        f"checkpoint {ckpt.path.name}")
    maps = sorted((run / "maps").glob("episode_*.npz"))
    if maps:
        from gsrl.plotting import load_map

        return load_map(maps[-1]), f"map snapshot {maps[-1].name}"
    raise ConfigError(f"--overlay graph: the run in {str(run)!r} keeps no graph (neither a "
                      "checkpoint with a graph nor maps/episode_*.npz; gsrl runs keep one, "
                      "other algorithms with graph_stats: true)")


def run_graph_feed(run_dir: str | Path, checkpoint: Path | None = None) -> Any:
    """The run's final :class:`~gsrl.proposers.graph_feed.GraphFeed`, from its newest
    checkpoint (written when a run ends), or from the checkpoint directory ``checkpoint``;
    ``None`` when there is none."""
    from gsrl.sb3.checkpoint import (
        CheckpointError,
        find_checkpoint,
        list_checkpoints,
        load_checkpoint,
    )

    run = Path(run_dir)
    if not list_checkpoints(run):
        return None
    try:
        ckpt = find_checkpoint(run) if checkpoint is None else load_checkpoint(checkpoint)
    except CheckpointError:
        return None
    try:
        return _restore_feed(ckpt.state["episode"], ckpt.arrays)
    finally:
        ckpt.close()


def _restore_feed(tree: Any, arrays: Any) -> Any:
    """Rebuild the :class:`~gsrl.proposers.graph_feed.GraphFeed` of a checkpoint's
    between-episodes tree (``state["episode"]``); ``None`` when the run has none. The feed
    holds plain gsrl objects and arrays only, so it is rebuilt without the rest of the run."""
    from gsrl import state as tree_state

    entry = dict((k, v) for k, v in tree["__dict__"]).get("feed")
    if entry is None:
        return None
    path = "episode.v1"   # the entry's path when it is stored in place (key "feed")
    if isinstance(entry, dict) and "__ref__" in entry:   # stored with the proposer first
        path = entry["__ref__"]
        entry = _subtree(tree, path.split(".")[1:])
    return tree_state.restore(entry, arrays, {}, into=None, prefix=path)


def _subtree(tree: Any, parts: list[str]) -> Any:
    """Follow a :mod:`gsrl.state` path (``v0.feed``: value 0 of a dict, attribute ``feed``)."""
    for part in parts:
        if isinstance(tree, dict) and "__dict__" in tree:
            tree = tree["__dict__"][int(part[1:])][0 if part[0] == "k" else 1]
        elif isinstance(tree, dict) and "__obj__" in tree:
            tree = tree["attrs"][part]
        elif isinstance(tree, list):
            tree = tree[int(part)]
        else:
            raise ConfigError(f"checkpoint: cannot follow {part!r} in the graph's state")
    return tree


def _maze_geometry(env: gym.Env) -> tuple[float, float, float] | None:
    """``(width, height, offset)`` of a maze render in world units, where a goal ``g`` sits
    at world ``g + offset``; ``None`` for envs that are not our 2-D mazes."""
    from gsrl.envs.grid_maze import GridMazeEnv
    from gsrl.envs.point_maze import PointMazeEnv

    base = env.unwrapped
    if isinstance(base, PointMazeEnv):
        return float(base.layout.width), float(base.layout.height), 0.0
    if isinstance(base, GridMazeEnv):   # cell (x, y) is the unit square around goal (x, y)
        return float(base.layout.width), float(base.layout.height), 0.5
    return None


def graph_layer(snap: dict[str, np.ndarray], width: float, height: float, offset: float,
                shape: tuple[int, int]) -> np.ndarray:
    """The graph drawn alone on a transparent ``(H, W, 4)`` float layer in ``[0, 1]``.

    :param snap: map-snapshot arrays (``nodes``, ``node_ag``, ``edges``, ``certainty``,
        ``boundary``, ``action_size``)
    :param width: the maze's width in world units (the render's full width)
    :param height: its height
    :param offset: world = goal + offset
    :param shape: ``(H, W)`` of the render
    """
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.collections import LineCollection
    from matplotlib.figure import Figure

    h_px, w_px = shape
    dpi = 100.0
    fig = Figure(figsize=(w_px / dpi, h_px / dpi), dpi=dpi)
    fig.patch.set_alpha(0.0)
    canvas = FigureCanvasAgg(fig)
    ax = fig.add_axes((0.0, 0.0, 1.0, 1.0))
    ax.set_axis_off()
    ax.patch.set_alpha(0.0)
    ax.set_xlim(0.0, width)
    ax.set_ylim(0.0, height)
    nodes = np.asarray(snap["nodes"])
    xy = np.asarray(snap["node_ag"], dtype=np.float64).reshape(nodes.size, -1)[:, :2] + offset
    known = np.all(np.isfinite(xy), axis=1)
    index = {int(c): i for i, c in enumerate(nodes)}
    segments = [(xy[index[int(u)]], xy[index[int(v)]]) for u, v in np.asarray(snap["edges"])
                if u != v and int(u) in index and int(v) in index
                and known[index[int(u)]] and known[index[int(v)]]]
    px_per_unit = w_px / width
    pt = 72.0 / dpi    # points per pixel
    if segments:
        ax.add_collection(LineCollection(segments, colors="0.35", alpha=0.55,
                                         linewidths=max(0.8, 0.04 * px_per_unit) * pt))
    radius_px = max(2.5, 0.16 * px_per_unit)
    size = (2 * radius_px * pt) ** 2
    certainty = np.asarray(snap["certainty"], dtype=np.float64)
    ax.scatter(xy[known, 0], xy[known, 1], c=certainty[known], cmap="viridis", vmin=0,
               vmax=max(int(snap["action_size"]), 1), s=size, edgecolors="none")
    ring = known & np.asarray(snap["boundary"], dtype=bool)
    ax.scatter(xy[ring, 0], xy[ring, 1], s=size * 2.2, facecolors="none",
               edgecolors="tab:red", linewidths=max(1.0, 0.05 * px_per_unit) * pt)
    canvas.draw()
    layer = np.asarray(canvas.buffer_rgba(), dtype=np.float64) / 255.0
    if layer.shape[:2] != (h_px, w_px):   # matplotlib rounds the figure size to pixels
        fixed = np.zeros((h_px, w_px, 4))
        hh, ww = min(h_px, layer.shape[0]), min(w_px, layer.shape[1])
        fixed[:hh, :ww] = layer[:hh, :ww]
        layer = fixed
    return layer


def _under_maze(layer: np.ndarray) -> Callable[[np.ndarray], np.ndarray]:
    """Composite ``layer`` onto a render's free-space pixels only (walls, goal and agent are
    drawn over the graph)."""
    alpha = layer[..., 3:]
    # free space is white, so the graph over it is one fixed image
    on_free = np.rint(_FREE * (1.0 - alpha) + layer[..., :3] * 255.0 * alpha).astype(np.uint8)

    def apply(img: np.ndarray) -> np.ndarray:
        if img.shape[:2] != layer.shape[:2]:
            raise RuntimeError(f"render of size {img.shape[:2]}, overlay of {layer.shape[:2]}")
        free = np.all(img == _FREE, axis=-1, keepdims=True)
        return np.where(free, on_free, img)

    return apply


# ------------------------------------------------------------------------------ recording

def _is_maze(env_id: str) -> bool:
    """Whether ``env_id`` is one of our 2-D mazes (by its registered entry point)."""
    from gsrl.envs.presets import get_preset

    try:
        entry = gym.spec(get_preset(env_id).gym_id).entry_point
    except (gym.error.Error, KeyError):
        return False
    return isinstance(entry, str) and entry in _MAZE_ENTRY_POINTS


def video_render_kwargs(env_id: str) -> dict[str, Any]:
    """The env kwargs a video renders with: ``render_mode="rgb_array"``, and for the point
    and grid mazes a resolution of ``VIDEO_PIXELS`` on the longer side (at least 12 px per
    unit, the envs' default)."""
    kwargs: dict[str, Any] = {"render_mode": "rgb_array"}
    if _is_maze(env_id):
        kwargs.update(_maze_resolution(env_id))
    return kwargs


def _maze_resolution(env_id: str) -> dict[str, Any]:
    from gsrl.envs.grid_maze import GridMazeEnv
    from gsrl.envs.presets import make_env

    probe = make_env(env_id, evaluation=True)
    try:
        base = probe.unwrapped
        layout = base.layout  # type: ignore[attr-defined]
        per_unit = max(12, math.ceil(VIDEO_PIXELS / max(layout.width, layout.height)))
        key = ("render_pixels_per_cell" if isinstance(base, GridMazeEnv)
               else "render_pixels_per_unit")
        return {key: per_unit}
    finally:
        probe.close()


def record_video(run_dir: str | Path, out: str | Path, episodes: int = 1,
                 fps: float | None = None, seed: int | None = None,
                 overlay: str | None = None, env_kwargs: dict[str, Any] | None = None,
                 plan: bool = True, trust_pickle: bool = False,
                 test_time: dict[str, Any] | None = None, checkpoint: bool = False
                 ) -> VideoResult:
    """Play a saved run's evaluation episodes and write them as a video (see module docstring).

    :param run_dir: a finished run directory
    :param out: ``.mp4`` or ``.gif`` file (parent directories are created)
    :param episodes: evaluation episodes to record
    :param fps: frames per second (default: the env's ``render_fps``, else 30)
    :param seed: evaluation env seed (default: the run's evaluation seed, as ``gsrl eval``)
    :param overlay: ``"graph"``: draw the run's graph under the maze (point/grid mazes only)
    :param env_kwargs: extra evaluation-env kwargs, e.g. ``max_episode_steps=50`` for a short
        clip (success is then judged at that step)
    :param plan: with the run's test-time planner, if it has one (``gsrl eval --policy-only``)
    :param trust_pickle: load SB3's ``model.zip`` of a run without ``model/`` (unpickles it;
        :func:`gsrl.evaluate.load_run`)
    :param test_time: test-time keys to play with instead of the run's
        (:data:`gsrl.evaluate.TEST_TIME_KEYS`)
    :param checkpoint: the newest checkpoint's networks instead of the final model's
        (``gsrl eval --checkpoint``; :func:`gsrl.evaluate.load_run`)
    :raises ConfigError: bad input (not a run, unknown format, missing writer, an overlay the
        env or run does not have, a MuJoCo env that cannot render offscreen)
    """
    from gsrl.evaluate import load_run, load_run_config
    from gsrl.sb3.normalize import dummy_of

    path = check_video_path(out)
    if overlay is not None and overlay not in OVERLAYS:
        raise ConfigError(f"--overlay {overlay!r}: the overlays are {', '.join(OVERLAYS)}")
    if fps is not None and not (math.isfinite(fps) and fps > 0):
        raise ConfigError(f"--fps {fps:g}: must be > 0")
    if episodes < 1:
        raise ConfigError(f"episodes={episodes} must be >= 1")
    config = load_run_config(run_dir)
    maze = _is_maze(config.env)
    if overlay is not None and not maze:
        raise ConfigError(f"--overlay {overlay} draws on the 2-D point and grid mazes only, "
                          f"not on {config.env}")
    snap, source = graph_snapshot(run_dir, config.env) if overlay else (None, None)
    inner: gym.Env | None = None   # the eval env under the VecEnv, once built

    def overlay_for(shape: tuple[int, int]) -> Callable[[np.ndarray], np.ndarray]:
        assert snap is not None and inner is not None
        geometry = _maze_geometry(inner)
        assert geometry is not None  # the env is a maze (checked above)
        return _under_maze(graph_layer(snap, *geometry, shape=shape))

    framer = _Framer(overlay_for if snap is not None else None)
    tmp = path.with_name(f".{path.stem}.partial{path.suffix}")
    writer: _Mp4Writer | _GifWriter | None = None

    def write(frame: np.ndarray) -> None:
        nonlocal writer
        if writer is None:
            path.parent.mkdir(parents=True, exist_ok=True)
            writer = _open_writer(tmp, chosen_fps)
        writer.append(frame)

    recording = _Recording(episodes, None, write, framer)
    run = load_run(run_dir, episodes=episodes, seed=seed,
                   env_kwargs={**video_render_kwargs(config.env), **(env_kwargs or {})},
                   wrap=lambda env: _FrameRecorder(env, recording), plan=plan,
                   trust_pickle=trust_pickle, test_time=test_time, checkpoint=checkpoint)
    env = run.eval_env
    inner = dummy_of(env).envs[0]
    recording.max_steps = getattr(inner.spec, "max_episode_steps", None)
    chosen_fps = float(fps) if fps is not None else float(inner.metadata.get("render_fps")
                                                            or 30)
    try:
        try:
            obs = env.reset()
            while not recording.done:
                action, _ = run.model.predict(obs, deterministic=True)
                obs, _rewards, _dones, _infos = env.step(action)
        except _RenderFailed as exc:
            raise _render_error(config.env, str(exc)) from None
        if writer is not None:
            writer.close()
        os.replace(tmp, path)
    finally:
        env.close()
        if tmp.exists():
            tmp.unlink()
    assert framer.size is not None
    return VideoResult(path, recording.lengths, recording.successes, recording.frames,
                       framer.size, chosen_fps, source)


def _render_error(env_id: str, detail: str) -> ConfigError:
    """A one-line error for an env that cannot render (MuJoCo without a working GL)."""
    gl = os.environ.get("MUJOCO_GL")
    if gl is not None and not _is_maze(env_id):
        return ConfigError(f"{env_id} cannot render offscreen with MUJOCO_GL={gl} ({detail}); "
                           "headless MuJoCo rendering needs EGL (e.g. apt install libegl1) or "
                           "OSMesa (apt install libosmesa6, then MUJOCO_GL=osmesa)")
    return ConfigError(f"{env_id} cannot render an rgb_array frame ({detail})")
