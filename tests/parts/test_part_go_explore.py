"""gsrl.go_explore: the training env counts reached steps, the model acts randomly after."""

from __future__ import annotations

import numpy as np
import pytest

from gsrl.baselines.mega import GoExploreWrapper
from gsrl.envs.presets import make_env
from gsrl.proposers.base import EnvGoalProposer
from gsrl.proposers.parts.go_explore import GoExplore
from gsrl.sb3.wrappers import BehaviourGoalWrapper


class _Model:
    extra_random_prob = None


def test_wraps_the_training_env_and_hooks_the_model() -> None:
    behaviour = BehaviourGoalWrapper(make_env("PointMaze-U"), EnvGoalProposer())
    part = GoExplore(0.25)
    env = part.wrap_train(behaviour, behaviour)
    assert isinstance(env, GoExploreWrapper) and env.env is behaviour
    model = _Model()
    part.attach(model)  # type: ignore[arg-type]
    assert model.extra_random_prob == env.random_prob
    env.reset(seed=0)
    env.count = 3                                  # reached at 3 steps so far
    assert model.extra_random_prob() == pytest.approx(0.75)
    env.count = 9
    assert model.extra_random_prob() == 1.0
    env.step(np.zeros(2, np.float32))
    with pytest.raises(ValueError, match="go_explore"):
        GoExplore(0.0)
