"""The HER benchmark's input normaliser as an SB3 ``VecNormalize``.

OpenAI's HER (Andrychowicz et al. 2017; the settings the paper's App. F.3 builds on) feeds its
networks ``clip((x - mean) / std, -5, 5)`` with running statistics of the observations and of
the goals, one statistic shared by achieved and desired goals. SB3 does the same through
:class:`~stable_baselines3.common.vec_env.VecNormalize` wrapped around the training VecEnv:
the replay buffer keeps raw transitions (``get_original_obs``) and SB3's HER buffer normalises
every sampled batch after relabelling, acting sees normalised observations, and EvalCallback
copies the statistics into a ``VecNormalize`` around the evaluation env before each
evaluation. :class:`GoalVecNormalize` adds what HER does differently:

- ``achieved_goal`` and ``desired_goal`` share **one** running statistic (the same
  ``RunningMeanStd`` object under both keys, updated with both). With one statistic per key, a
  fixed training target (``PointMaze-U-Far``) has a desired-goal variance of ~0 and every
  relabelled goal would be normalised to +-``clip``;
- the standard deviation is floored at 0.01 (``epsilon = 1e-4`` under the square root; HER's
  ``eps = 0.01``), so a constant input dimension is not blown up;
- no reward normalisation (sparse -1/0 rewards are used as they are).

The transition graph, the goal proposers and every goal they return stay in raw goal
coordinates: they live inside the VecEnv, below this wrapper. Value queries of the proposers
go through :func:`gsrl.sb3.agents.value_function`, which normalises with the same statistics.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from gymnasium import spaces
from stable_baselines3.common.running_mean_std import RunningMeanStd
from stable_baselines3.common.vec_env import DummyVecEnv, VecEnv, VecEnvWrapper, VecNormalize

__all__ = ["GOAL_KEYS", "STD_FLOOR", "GoalVecNormalize", "dummy_of", "find_normaliser",
           "load_normaliser_file", "normaliser_state", "save_normaliser_file",
           "set_normaliser_state"]

GOAL_KEYS = ("achieved_goal", "desired_goal")
STD_FLOOR = 0.01
"""smallest standard deviation an input is divided by (HER's ``eps``)"""
NORMALISER_FILE = "normaliser.npz"
"""the statistics saved beside ``model.zip`` (``gsrl eval`` needs them)"""


class GoalVecNormalize(VecNormalize):
    """``VecNormalize`` over a GoalEnv's dict observations, goals sharing one statistic.

    :param venv: the VecEnv to wrap (its observation space a Dict with ``observation``,
        ``achieved_goal`` and ``desired_goal``)
    :param clip: normalised values are clipped to ``[-clip, clip]`` (HER: 5)
    :param training: update the statistics from the observations that pass through
    """

    def __init__(self, venv: VecEnv, clip: float = 5.0, training: bool = True):
        space = venv.observation_space
        assert isinstance(space, spaces.Dict), "GoalVecNormalize needs dict observations"
        keys = [k for k in ("observation", *GOAL_KEYS) if k in space.spaces]
        super().__init__(venv, training=training, norm_obs=True, norm_reward=False,
                         clip_obs=float(clip), epsilon=STD_FLOOR**2, norm_obs_keys=keys)
        if all(k in self.obs_rms for k in GOAL_KEYS):
            # one statistic for both goal keys: the same object, updated with both
            self.obs_rms["desired_goal"] = self.obs_rms["achieved_goal"]

    def groups(self) -> dict[str, RunningMeanStd]:
        """The distinct statistics by name: ``observation`` and ``goal`` (shared)."""
        out: dict[str, RunningMeanStd] = {}
        for key, rms in self.obs_rms.items():
            name = "goal" if key in GOAL_KEYS else key
            out.setdefault(name, rms)
        return out


def find_normaliser(vec_env: VecEnv | None) -> GoalVecNormalize | None:
    """The :class:`GoalVecNormalize` in a chain of VecEnv wrappers, if there is one."""
    env = vec_env
    while isinstance(env, VecEnvWrapper):
        if isinstance(env, GoalVecNormalize):
            return env
        env = env.venv
    return None


def dummy_of(vec_env: VecEnv) -> DummyVecEnv:
    """The :class:`DummyVecEnv` under any VecEnv wrappers (its ``envs`` are the gym envs)."""
    env = vec_env
    while isinstance(env, VecEnvWrapper):
        env = env.venv
    assert isinstance(env, DummyVecEnv), f"expected a DummyVecEnv, found {type(env).__name__}"
    return env


def normaliser_state(norm: GoalVecNormalize) -> dict[str, np.ndarray]:
    """The statistics as plain arrays: ``{name}.mean``, ``{name}.var``, ``{name}.count``."""
    out: dict[str, np.ndarray] = {}
    for name, rms in norm.groups().items():
        out[f"{name}.mean"] = np.array(rms.mean, dtype=np.float64, copy=True)
        out[f"{name}.var"] = np.array(rms.var, dtype=np.float64, copy=True)
        out[f"{name}.count"] = np.array(rms.count, dtype=np.float64)
    return out


def set_normaliser_state(norm: GoalVecNormalize, state: dict[str, np.ndarray]) -> None:
    """Write :func:`normaliser_state`'s arrays back (in place, keeping the shared object).

    :raises ValueError: a statistic is missing or has another shape
    """
    for name, rms in norm.groups().items():
        try:
            mean, var = np.asarray(state[f"{name}.mean"]), np.asarray(state[f"{name}.var"])
            count = float(np.asarray(state[f"{name}.count"]))
        except KeyError as exc:
            raise ValueError(f"normaliser statistics miss {exc.args[0]!r}") from None
        if mean.shape != rms.mean.shape or var.shape != rms.var.shape:
            raise ValueError(f"normaliser statistic {name!r} has shape {mean.shape}, this run's "
                             f"inputs have {rms.mean.shape}")
        rms.mean = mean.astype(np.float64).copy()
        rms.var = var.astype(np.float64).copy()
        rms.count = count


def save_normaliser_file(norm: GoalVecNormalize, run_dir: str | Path) -> Path:
    """Write the statistics to ``run_dir/normaliser.npz`` (no pickle)."""
    path = Path(run_dir) / NORMALISER_FILE
    np.savez(path, **normaliser_state(norm))  # type: ignore[arg-type]
    return path


def load_normaliser_file(run_dir: str | Path) -> dict[str, np.ndarray]:
    """Read ``run_dir/normaliser.npz``.

    :raises FileNotFoundError: the run has no saved statistics
    :raises ValueError: the file is not a statistics archive
    """
    path = Path(run_dir) / NORMALISER_FILE
    try:
        with np.load(path, allow_pickle=False) as data:
            return {k: np.array(data[k]) for k in data.files}
    except FileNotFoundError:
        raise
    except (OSError, ValueError) as exc:
        raise ValueError(f"{str(path)!r} is not a normaliser archive ({exc})") from None
