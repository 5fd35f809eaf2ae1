"""Videos of the agent: ``gsrl eval RUN_DIR --video out.mp4|.gif``.

Tiny runs are trained through the Python API; the videos are made through the command and
decoded back (mp4 with imageio, gif with Pillow) to check the frame rule: an episode of ``T``
steps gives ``T + 1`` frames. The mp4 tests need the video extra (skipped without it, unless
GSRL_REQUIRE_VIDEO is set, as in CI); the MuJoCo test needs the mujoco extra (GSRL_REQUIRE_MUJOCO
turns its skip into a failure).
"""

from __future__ import annotations

import itertools
import os
import shutil
import subprocess
import sys
from pathlib import Path

os.environ.setdefault("MUJOCO_GL", "egl")  # offscreen rendering, before MuJoCo is imported

import numpy as np
import pytest
from PIL import Image, ImageSequence
from typer.testing import CliRunner

import gsrl.envs  # noqa: F401  (registers the ids)
from gsrl.cli import app
from gsrl.config import ConfigError, build_config
from gsrl.envs._common import WALL_RGB
from gsrl.envs.presets import make_env
from gsrl.train import train
from gsrl.video import graph_snapshot, record_video, video_render_kwargs


def _video_extra_missing() -> bool:
    try:
        import imageio  # noqa: F401
        import imageio_ffmpeg  # noqa: F401
    except ImportError:
        if os.environ.get("GSRL_REQUIRE_VIDEO"):
            raise
        return True
    return False


needs_video_extra = pytest.mark.skipif(_video_extra_missing(),
                                       reason="the video extra (imageio, imageio-ffmpeg)")

TINY = ["steps=400", "learning_starts=200", "gradient_steps=2", "batch_size=16",
        "eval_freq=400", "eval_episodes=1", "net_arch=16,16", "progress_bar=false",
        "threads=1", "gsrl.selector_steps=1", "map_episodes=2",
        "buffer_size=20000"]


@pytest.fixture(scope="module")
def point_run(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A tiny GSRL run on PointMaze-U: 2 training episodes, a map after the second."""
    run_dir = tmp_path_factory.mktemp("video") / "point"
    train(build_config(None, [*TINY, "env=PointMaze-U", "algo=gsrl"]), run_dir, echo=False)
    return run_dir


@pytest.fixture(scope="module")
def grid_run(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A tiny GSRL run on GridMaze-U (DQN)."""
    run_dir = tmp_path_factory.mktemp("video") / "grid"
    train(build_config(None, [*TINY, "env=GridMaze-U", "algo=gsrl"]), run_dir, echo=False)
    return run_dir


def eval_cli(*args: str) -> tuple[int, str]:
    result = CliRunner().invoke(app, ["eval", *args])
    return result.exit_code, result.output


def reported_lengths(output: str) -> list[int]:
    """Episode lengths from `gsrl eval --video`'s first line: '... (lengths 500, 500)'."""
    line = output.splitlines()[0]
    return [int(t) for t in line.split("(lengths ")[1].rstrip(")").split(", ")]


def gif_frames(path: Path) -> tuple[list[np.ndarray], list[int]]:
    """Every frame of a GIF (RGB) and its delay in ms."""
    with Image.open(path) as im:
        frames, delays = [], []
        for frame in ImageSequence.Iterator(im):
            frames.append(np.asarray(frame.convert("RGB")))
            delays.append(int(frame.info["duration"]))
    return frames, delays


def mp4_frames(path: Path) -> list[np.ndarray]:
    import imageio.v3 as iio

    return list(iio.imiter(path, plugin="FFMPEG"))


def reference_render(env_id: str) -> np.ndarray:
    """What the video's env renders after its reset: the maze, goal and agent."""
    env = make_env(env_id, evaluation=True, **video_render_kwargs(env_id))
    env.reset(seed=0)
    frame = env.render()
    env.close()
    assert frame is not None
    return frame


def check_frame_geometry(frame: np.ndarray, render: np.ndarray, tolerance: float) -> None:
    """A video frame is the render (top-left), padded to even sizes, with a caption below."""
    h, w = render.shape[:2]
    assert frame.shape[1] == w + w % 2
    assert frame.shape[0] > h and frame.shape[0] % 2 == 0
    walls = np.all(render == WALL_RGB, axis=-1)
    assert walls.any()
    diff = np.abs(frame[:h, :w][walls].astype(float) - render[walls].astype(float))
    assert diff.mean() < tolerance   # the walls are where the env draws them


# ---------------------------------------------------------------------- the frame rule
@needs_video_extra
def test_mp4_of_a_pointmaze_run_through_the_command(point_run: Path, tmp_path: Path) -> None:
    out = tmp_path / "clip" / "point.mp4"   # parent directories are created
    p = subprocess.run([sys.executable, "-m", "gsrl.cli", "eval", str(point_run), "--video",
                        str(out), "--episodes", "2"], capture_output=True, text=True,
                       timeout=900, env={**os.environ, "PYTHONWARNINGS": "ignore"})
    assert p.returncode == 0, p.stderr
    lengths = reported_lengths(p.stdout)
    assert lengths == [500, 500]   # the point maze never ends early: the eval length
    frames = mp4_frames(out)
    assert len(frames) == sum(t + 1 for t in lengths)
    assert f"{len(frames)} frames" in p.stdout and "30 fps" in p.stdout   # the env's render_fps
    render = reference_render("PointMaze-U")
    assert max(render.shape[:2]) == 360   # VIDEO_PIXELS
    assert {f.shape for f in frames} == {frames[0].shape}
    check_frame_geometry(frames[0], render, tolerance=12.0)
    assert not list(out.parent.glob(".*partial*"))   # the temporary file was moved into place


def test_gif_of_a_gridmaze_run_keeps_every_frame(grid_run: Path, tmp_path: Path) -> None:
    out = tmp_path / "grid.gif"
    code, output = eval_cli(str(grid_run), "--video", str(out), "--fps", "20")
    assert code == 0, output
    lengths = reported_lengths(output)
    assert lengths == [500]
    frames, delays = gif_frames(out)
    # the caption (episode, step) differs between frames, so Pillow merges none of them
    assert len(frames) == sum(t + 1 for t in lengths)
    assert set(delays) == {50}   # 20 fps
    render = reference_render("GridMaze-U")
    check_frame_geometry(frames[0], render, tolerance=3.0)
    # the agent moves in the render part or the caption counts on: consecutive frames differ
    assert all(not np.array_equal(a, b) for a, b in itertools.pairwise(frames))


def test_short_episodes_from_python(point_run: Path, tmp_path: Path) -> None:
    clip = record_video(point_run, tmp_path / "short.gif", episodes=3,
                        env_kwargs={"max_episode_steps": 7})
    assert clip.episode_lengths == [7, 7, 7]
    assert clip.frames == 3 * 8
    frames, _ = gif_frames(clip.path)
    assert len(frames) == clip.frames
    assert frames[0].shape[:2] == clip.frame_size
    render = reference_render("PointMaze-U")
    for first in (0, 8, 16):   # each episode's reset frame, then its 7 steps
        check_frame_geometry(frames[first], render, tolerance=3.0)


# ---------------------------------------------------------------------- graph overlay
def node_pixels(snap: dict[str, np.ndarray], render: np.ndarray, width: float,
                offset: float) -> np.ndarray:
    """Pixel (row, col) of each graph node with a representative, world y up."""
    xy = snap["node_ag"][:, :2] + offset
    xy = xy[np.all(np.isfinite(xy), axis=1)]
    ppu = render.shape[1] / width
    cols = np.clip((xy[:, 0] * ppu).astype(int), 0, render.shape[1] - 1)
    rows = np.clip((render.shape[0] - xy[:, 1] * ppu).astype(int), 0, render.shape[0] - 1)
    return np.stack([rows, cols], axis=1)


@pytest.mark.parametrize(("fixture", "env_id", "offset"),
                         [("point_run", "PointMaze-U", 0.0), ("grid_run", "GridMaze-U", 0.5)])
def test_overlay_draws_the_graph_under_the_maze(fixture: str, env_id: str, offset: float,
                                                tmp_path: Path,
                                                request: pytest.FixtureRequest) -> None:
    run_dir: Path = request.getfixturevalue(fixture)
    kwargs = {"episodes": 1, "env_kwargs": {"max_episode_steps": 5}}
    plain = record_video(run_dir, tmp_path / "plain.gif", **kwargs)
    drawn = record_video(run_dir, tmp_path / "graph.gif", overlay="graph", **kwargs)
    assert plain.overlay_source is None
    assert drawn.overlay_source is not None and drawn.overlay_source.startswith("checkpoint")
    assert drawn.frames == plain.frames == 6 and drawn.frame_size == plain.frame_size
    (p0, *_), _ = gif_frames(plain.path)
    (g0, *_), _ = gif_frames(drawn.path)
    render = reference_render(env_id)
    h, w = render.shape[:2]
    snap, _source = graph_snapshot(run_dir, env_id)
    assert snap["nodes"].size > 5
    # white in the maze's render and not under the agent (which hides a node in both frames)
    agent = np.abs(p0[:h, :w].astype(int) - render.astype(int)).sum(axis=-1) > 30
    free = np.all(render == 255, axis=-1) & ~agent
    pix = node_pixels(snap, render, width=15.0, offset=offset)
    on_free = pix[free[pix[:, 0], pix[:, 1]]]
    assert len(on_free) > 5
    moved = np.abs(g0[on_free[:, 0], on_free[:, 1]].astype(int)
                   - p0[on_free[:, 0], on_free[:, 1]].astype(int)).sum(axis=1)
    assert np.all(moved > 30)   # a coloured node where the plain frame is white
    walls = np.all(render == WALL_RGB, axis=-1)
    wall_diff = np.abs(g0[:h, :w][walls].astype(int) - p0[:h, :w][walls].astype(int))
    assert wall_diff.max() <= 12   # walls are drawn over the graph, unchanged
    # the final graph: the checkpoint written when the run ended covers the last map snapshot
    last_map = np.load(run_dir / "maps" / "episode_00002.npz")
    assert set(last_map["nodes"].tolist()) <= set(snap["nodes"].tolist()) | \
        {int(last_map["start"])}
    assert {tuple(e) for e in snap["edges"].tolist()} == \
        {tuple(e) for e in last_map["edges"].tolist()}


def test_overlay_falls_back_to_the_map_snapshot(point_run: Path, tmp_path: Path) -> None:
    copy = tmp_path / "run"
    shutil.copytree(point_run, copy, ignore=shutil.ignore_patterns("checkpoints"))
    snap, source = graph_snapshot(copy, "PointMaze-U")
    assert source == "map snapshot episode_00002.npz" and snap["nodes"].size > 5
    shutil.rmtree(copy / "maps")
    out = tmp_path / "x.gif"
    code, output = eval_cli(str(copy), "--video", str(out), "--overlay", "graph")
    assert code == 2 and output.startswith("gsrl: error: --overlay graph: the run in")
    assert "keeps no graph" in output and len(output.strip().splitlines()) == 1
    assert not out.exists()


# ---------------------------------------------------------------------- bad input
@pytest.mark.parametrize(("args", "message"), [
    (["--video", "{tmp}/a.avi"], "extension '.avi'; the video formats are .mp4, .gif"),
    (["--video", "{tmp}/noext"], "no extension"),
    (["--video", "{tmp}"], "is a directory"),
    (["--video", "{tmp}/a.gif", "--overlay", "heatmap"], "--overlay 'heatmap': the overlays"),
    (["--video", "{tmp}/a.gif", "--fps", "0"], "--fps 0: must be > 0"),
    (["--video", "{tmp}/a.gif", "--episodes", "0"], "episodes=0 must be >= 1"),
    (["--overlay", "graph"], "--overlay needs --video FILE"),
    (["--fps", "10"], "--fps needs --video FILE"),
])
def test_bad_video_options_are_one_line_errors(point_run: Path, tmp_path: Path,
                                               args: list[str], message: str) -> None:
    before = sorted(tmp_path.iterdir())
    code, output = eval_cli(str(point_run), *[a.format(tmp=tmp_path) for a in args])
    assert code == 2, output
    assert output.startswith("gsrl: error: ") and len(output.strip().splitlines()) == 1
    assert message in output, output
    assert sorted(tmp_path.iterdir()) == before   # nothing written


def test_not_a_run_directory(tmp_path: Path) -> None:
    code, output = eval_cli(str(tmp_path), "--video", str(tmp_path / "a.gif"))
    assert code == 2 and "is not a gsrl run directory" in output
    assert len(output.strip().splitlines()) == 1 and not (tmp_path / "a.gif").exists()


def test_missing_writer_names_the_extra(point_run: Path, tmp_path: Path,
                                        monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setitem(sys.modules, "imageio_ffmpeg", None)   # import fails as if absent
    code, output = eval_cli(str(point_run), "--video", str(tmp_path / "a.mp4"))
    assert code == 2
    assert output.strip() == ("gsrl: error: writing .mp4 needs the video extra: "
                              "pip install 'gsrl[video]'")
    with pytest.raises(ConfigError, match="video extra"):
        record_video(point_run, tmp_path / "b.mp4")


# ---------------------------------------------------------------------- MuJoCo
def _require_mujoco() -> None:
    if os.environ.get("GSRL_REQUIRE_MUJOCO"):
        import gymnasium_robotics  # noqa: F401
        import mujoco  # noqa: F401
    else:
        pytest.importorskip("mujoco")
        pytest.importorskip("gymnasium_robotics")


@needs_video_extra
def test_fetchpush_video_renders_headless(tmp_path: Path) -> None:
    _require_mujoco()
    run_dir = tmp_path / "fetch"
    train(build_config(None, [*TINY, "env=FetchPush", "algo=gsrl", "steps=100",
                              "learning_starts=100", "map_episodes=1"]), run_dir, echo=False)
    clip = record_video(run_dir, tmp_path / "fetch.mp4", episodes=2,
                        env_kwargs={"max_episode_steps": 12})
    assert clip.episode_lengths == [12, 12]
    frames = mp4_frames(clip.path)
    assert len(frames) == sum(t + 1 for t in clip.episode_lengths)
    assert frames[0].shape[:2] == clip.frame_size and clip.frame_size[1] == 480
    scene = frames[0][:480]
    assert scene.std() > 10   # a rendered scene, not a blank frame
    # the target site: FetchPush draws the goal as a red sphere
    red = (scene[..., 0] > 150) & (scene[..., 1] < 90) & (scene[..., 2] < 90)
    assert red.sum() > 20
    code, output = eval_cli(str(run_dir), "--video", str(tmp_path / "g.gif"), "--overlay",
                            "graph")
    assert code == 2 and output.strip() == ("gsrl: error: --overlay graph draws on the 2-D "
                                            "point and grid mazes only, not on FetchPush")
