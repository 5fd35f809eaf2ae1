"""GoalGAN: automatic goal generation for RL agents (Florensa et al., ICML 2018).

"Automatic Goal Generation for Reinforcement Learning Agents", Carlos Florensa, David Held,
Xinyang Geng, Pieter Abbeel (code: ``rllab-curriculum``). Behaviour goals come from a
least-squares GAN trained to generate *goals of intermediate difficulty* (GOID): goals whose
empirical success rate lies in ``[R_min, R_max] = [0.1, 0.9]``. Each round (their outer
iteration):

1. goals: 2/3 new ones from the generator (plus Gaussian noise, 0.5), 1/3 replayed from the
   collection of past GOID goals (their 200 new / 100 old);
2. the agent trains on them; each goal's success rate is measured;
3. every goal is labelled GOID or not (:func:`goid_labels`), the LSGAN is trained on the labels
   (:class:`LSGAN`, ``a, b, c = -1, 1, 0``; 5 outer iterations of 200 discriminator and 5
   generator steps), and GOID goals join the replay collection (:class:`GoalCollection`).

Before the first round the GAN is pretrained on goals all labelled good: uniform over the goal
bounds (their ``pretrain_uniform``) or achieved goals of the whole warm-up (their
``smart_init``).

**Off-policy adaptation** (listed with reasons in ``docs/implementation_details.md``): the
original trains TRPO for several iterations per round on thousands of episodes and labels
goals from those paths. Here the success rates come from the agent's own DDPG/DQN training
episodes: a round is ``new_goals + old_goals`` goals, each played ``attempts`` times in turn,
an attempt a success when the goal was reached at some step (their ``goal_reached``) or at
the last step (``label_reached="last"``); the GAN learns from the last ``label_rounds``
rounds' labels and skips an update without a single GOID goal (``train_without_goid``).
Each round's labels per class, goal spread and success are logged under ``goal/``
(:func:`round_stats`).
"""

from __future__ import annotations

import itertools
from collections.abc import Sequence
from typing import Any

import numpy as np
import torch as th
from torch import nn

from gsrl.baselines._buffer import StateSource
from gsrl.proposers.base import GoalProposer

__all__ = ["LSGAN", "GoalCollection", "GoalGANProposer", "goid_labels", "reached", "round_stats"]


def goid_labels(success_rates: np.ndarray, r_min: float = 0.1, r_max: float = 0.9
                ) -> np.ndarray:
    """GOID labels: ``1`` where ``r_min <= success <= r_max`` else ``0`` (Florensa et al.
    Eq. 4, bounds inclusive as their ``label_states``).

    :param success_rates: empirical success rate per goal, in [0, 1]
    """
    r = np.asarray(success_rates, dtype=np.float64)
    return ((r >= r_min) & (r <= r_max)).astype(np.int64)


def round_stats(success_rates: np.ndarray, r_min: float = 0.1, r_max: float = 0.9
                ) -> dict[str, float]:
    """What a round's labels say: how many goals fell in each class and how often they were
    reached (logged once per round, under ``goal/``).

    - ``goal/goid_labels``: GOID goals, ``r_min <= success <= r_max``;
    - ``goal/easy_labels``: too easy, ``success > r_max``;
    - ``goal/hard_labels``: too hard, ``success < r_min``;
    - ``goal/goid_fraction``: the GOID share; ``goal/round_success``: the mean success rate.

    :param success_rates: empirical success rate per goal of the round
    """
    r = np.asarray(success_rates, dtype=np.float64)
    goid = goid_labels(r, r_min, r_max)
    return {"goal/goid_labels": float(goid.sum()),
            "goal/easy_labels": float(np.sum(r > r_max)),
            "goal/hard_labels": float(np.sum(r < r_min)),
            "goal/goid_fraction": float(goid.mean()) if len(r) else float("nan"),
            "goal/round_success": float(r.mean()) if len(r) else float("nan")}


def reached(info: dict[str, Any], when: str = "any") -> float:
    """Whether a finished episode reached its behaviour goal, from its last step's info.

    :param info: the last step's info (``is_success``: at the last step;
        ``behaviour_goal_reached_at``: first step it was reached, ``-1`` never)
    :param when: ``"any"``: reached at some step (falls back to ``is_success`` when the info
        lacks the step); ``"last"``: at the last step
    """
    last = float(info.get("is_success", 0.0))
    if when == "any" and "behaviour_goal_reached_at" in info:
        return float(info["behaviour_goal_reached_at"] > 0 or last > 0)
    return last


def _mlp(sizes: Sequence[int], out_act: nn.Module | None) -> nn.Sequential:
    layers: list[nn.Module] = []
    for a, b in itertools.pairwise(sizes[:-1]):  # hidden layers, each followed by ReLU
        layers += [nn.Linear(a, b), nn.ReLU()]
    layers.append(nn.Linear(sizes[-2], sizes[-1]))
    if out_act is not None:
        layers.append(out_act)
    return nn.Sequential(*layers)


class LSGAN:
    """Least-squares GAN over goals in ``[-1, 1]^d`` (the generator ends in ``tanh``).

    Losses (Florensa et al. Eq. 5-6 with ``a, b, c = -1, 1, 0``), for labelled goals ``(g, y)``
    and noise ``z``:

        L_D = E[y (D(g) - b)^2 + (1 - y) (D(g) - a)^2] + E_z[(D(G(z)) - a)^2]
        L_G = E_z[(D(G(z)) - c)^2]

    :param goal_dim: goal dimensions
    :param noise_size: size of ``z`` (theirs: 4)
    :param generator_layers: hidden sizes, ReLU (theirs: 256, 256)
    :param discriminator_layers: hidden sizes, ReLU (theirs: 128, 128)
    :param lr: Adam learning rate of both (theirs: 1e-3)
    :param batch_size: samples per step (theirs: 128)
    :param seed: torch seed of the initial weights and the noise
    """

    a, b, c = -1.0, 1.0, 0.0

    def __init__(self, goal_dim: int, noise_size: int = 4,
                 generator_layers: Sequence[int] = (256, 256),
                 discriminator_layers: Sequence[int] = (128, 128), lr: float = 1e-3,
                 batch_size: int = 128, seed: int = 0):
        self.gen_torch = th.Generator().manual_seed(seed)
        with th.random.fork_rng():
            th.manual_seed(seed)
            self.generator = _mlp([noise_size, *generator_layers, goal_dim], nn.Tanh())
            self.discriminator = _mlp([goal_dim, *discriminator_layers, 1], None)
        self.noise_size = int(noise_size)
        self.batch_size = int(batch_size)
        self.opt_g = th.optim.Adam(self.generator.parameters(), lr=lr)
        self.opt_d = th.optim.Adam(self.discriminator.parameters(), lr=lr)

    def _noise(self, n: int) -> th.Tensor:
        return th.randn(n, self.noise_size, generator=self.gen_torch)

    def sample(self, n: int, noise_scale: float = 1.0) -> np.ndarray:
        """``n`` generated goals in ``[-1, 1]^d``.

        :param noise_scale: std of the generator's input ``z`` (1: the distribution it was
            trained on; larger: the generator extrapolated, wider goals)
        """
        with th.no_grad():
            return self.generator(noise_scale * self._noise(n)).numpy().astype(np.float64)

    def train(self, goals: np.ndarray, labels: np.ndarray, outer_iters: int = 5,
              discriminator_iters: int = 200, generator_iters: int = 5) -> tuple[float, float]:
        """Their ``gan.train``: ``outer_iters`` x (discriminator steps, then generator steps).

        :param goals: labelled goals ``(n, d)`` in ``[-1, 1]^d``
        :param labels: ``(n,)`` 1 = GOID (real, "good"), 0 = not
        :return: last discriminator and generator losses
        """
        x = th.as_tensor(np.asarray(goals), dtype=th.float32)
        y = th.as_tensor(np.asarray(labels), dtype=th.float32).reshape(-1, 1)
        assert x.ndim == 2 and len(x) == len(y) and len(x) > 0, (x.shape, y.shape)
        loss_d = loss_g = th.tensor(float("nan"))
        n = self.batch_size
        for _ in range(outer_iters):
            # the generator is fixed during the discriminator steps: draw all their fakes (and
            # minibatch indices) at once, one forward pass instead of one per step
            with th.no_grad():
                fakes = self.generator(self._noise(discriminator_iters * n))
            indices = th.randint(len(x), (discriminator_iters, n), generator=self.gen_torch)
            for k in range(discriminator_iters):
                idx = indices[k]
                d_real, d_fake = self.discriminator(
                    th.cat([x[idx], fakes[k * n:(k + 1) * n]])).split(n)
                yb = y[idx]
                loss_d = (yb * (d_real - self.b) ** 2 + (1 - yb) * (d_real - self.a) ** 2).mean() \
                    + ((d_fake - self.a) ** 2).mean()
                self.opt_d.zero_grad()
                loss_d.backward()
                self.opt_d.step()
            for _ in range(generator_iters):
                loss_g = ((self.discriminator(self.generator(self._noise(self.batch_size)))
                           - self.c) ** 2).mean()
                self.opt_g.zero_grad()
                loss_g.backward()
                self.opt_g.step()
        return float(loss_d.detach()), float(loss_g.detach())


class GoalCollection:
    """Replay of past GOID goals: a goal joins only if no stored goal is within ``eps`` (their
    ``StateCollection(distance_threshold=coll_eps)``).

    :param eps: minimum distance between stored goals
    """

    def __init__(self, eps: float = 0.3):
        self.eps = float(eps)
        self.goals: list[np.ndarray] = []

    def __len__(self) -> int:
        return len(self.goals)

    def add(self, goals: np.ndarray) -> int:
        """Add the goals that are new (farther than ``eps`` from every stored one).

        :return: how many were added
        """
        added = 0
        for g in np.asarray(goals, dtype=np.float64):
            if not self.goals or np.min(np.linalg.norm(np.asarray(self.goals) - g, axis=1)) \
                    > self.eps:
                self.goals.append(g.copy())
                added += 1
        return added

    def sample(self, n: int, rng: np.random.Generator) -> np.ndarray:
        """``n`` stored goals, uniformly with replacement (``(0, d)`` when empty)."""
        if not self.goals:
            return np.zeros((0, 0))
        stored = np.asarray(self.goals)
        return stored[rng.integers(len(stored), size=n)]


class GoalGANProposer(GoalProposer):
    """Behaviour goals from the GoalGAN curriculum, one round at a time.

    :param low: lower goal bounds (the generator's ``[-1, 1]`` maps onto ``[low, high]``)
    :param high: upper goal bounds
    :param gan: the LSGAN (goal dimension = ``len(low)``)
    :param new_goals: generated goals per round
    :param old_goals: replayed GOID goals per round
    :param attempts: training episodes per goal per round (its success-rate estimate)
    :param r_min: lower GOID bound (0.1)
    :param r_max: upper GOID bound (0.9)
    :param goal_noise: std of the Gaussian noise added to generated goals, in goal units (0.5)
    :param collection_eps: minimum distance between replayed goals (their ``coll_eps``)
    :param gan_iters: ``(outer, discriminator, generator)`` iterations per round (5, 200, 5)
    :param pretrain_samples: goals the GAN is pretrained on, all labelled good
    :param pretrain: what they are: ``"warmup"``, achieved goals of the warm-up (their
        ``smart_init``) or ``"uniform"``, uniform over the goal bounds (their
        ``pretrain_uniform``, the first rounds' goals then spread over the whole goal space)
    :param pretrain_after: stored states needed before pretraining (the warm-up's length, so the
        GAN is pretrained on all of it, not on its first episode)
    :param pretrain_iters: ``(outer, discriminator, generator)`` iterations of the pretraining
        (``None``: ``gan_iters``, as their ``smart_init``)
    :param label_reached: which episodes count as reaching the goal for its label: ``"any"``
        (reached at some step: their ``goal_reached``, episodes ending on the goal) or
        ``"last"`` (at the last step, gsrl's success everywhere else)
    :param label_rounds: the GAN trains on the labelled goals of this many most recent rounds
        (1: the round's own, as theirs)
    :param wide_noise: std of the generator's input noise in the first round after pretraining;
        it falls linearly to 1 (theirs) over ``wide_rounds`` rounds (1: theirs throughout)
    :param wide_rounds: rounds over which the input noise narrows to 1
    :param train_without_goid: train the GAN on labels without a single GOID goal (theirs);
        ``False`` skips that update and keeps the generator as it is
    :param round_goals: snap goals to integer cells (grid envs)
    :param seed: seed of the proposer's generator
    """

    name = "goalgan"

    def __init__(self, low: Sequence[float] | np.ndarray, high: Sequence[float] | np.ndarray,
                 gan: LSGAN,
                 new_goals: int = 8, old_goals: int = 4, attempts: int = 2,
                 r_min: float = 0.1, r_max: float = 0.9, goal_noise: float = 0.5,
                 collection_eps: float = 0.3, gan_iters: tuple[int, int, int] = (5, 200, 5),
                 pretrain_samples: int = 1000, pretrain: str = "warmup", pretrain_after: int = 1,
                 pretrain_iters: tuple[int, int, int] | None = None, label_reached: str = "any",
                 label_rounds: int = 1, wide_noise: float = 1.0, wide_rounds: int = 1,
                 train_without_goid: bool = True, round_goals: bool = False, seed: int = 0):
        super().__init__()
        self.low = np.asarray(low, dtype=np.float64)
        self.high = np.asarray(high, dtype=np.float64)
        self.gan = gan
        self.new_goals, self.old_goals = int(new_goals), int(old_goals)
        self.attempts = int(attempts)
        self.r_min, self.r_max = float(r_min), float(r_max)
        self.goal_noise = float(goal_noise)
        self.collection = GoalCollection(collection_eps)
        self.gan_iters = gan_iters
        self.pretrain_samples = int(pretrain_samples)
        if pretrain not in ("warmup", "uniform"):
            raise ValueError(f"pretrain={pretrain!r}: choose 'warmup' or 'uniform'")
        self.pretrain = pretrain
        self.pretrain_after = max(1, int(pretrain_after))
        self.pretrain_iters = gan_iters if pretrain_iters is None else pretrain_iters
        if label_reached not in ("any", "last"):
            raise ValueError(f"label_reached={label_reached!r}: choose 'any' or 'last'")
        self.label_reached = label_reached
        self.label_rounds = max(1, int(label_rounds))
        self.wide_noise, self.wide_rounds = float(wide_noise), max(1, int(wide_rounds))
        self.train_without_goid = bool(train_without_goid)
        # the last ``label_rounds`` rounds' labelled goals (GAN units) and labels
        self.labelled: list[tuple[np.ndarray, np.ndarray]] = []
        self.round_goals = bool(round_goals)
        self.rng = np.random.default_rng(seed)
        self.source: StateSource | None = None
        self.pretrained = False
        self.goals = np.zeros((0, len(self.low)))
        self.successes = np.zeros((0, self.attempts))
        self.episode = 0          # episodes played in this round
        self.current: int | None = None
        self.n_replayed = 0
        self.rounds = 0
        self.stats: dict[str, float] = {}

    def set_state_source(self, source: StateSource) -> None:
        """Where warm-up achieved goals come from (the model's replay buffer)."""
        self.source = source

    # ------------------------------------------------------------------ scaling
    def to_unit(self, goals: np.ndarray) -> np.ndarray:
        """Goal coordinates -> the GAN's ``[-1, 1]``."""
        return 2.0 * (np.asarray(goals, dtype=np.float64) - self.low) / (self.high - self.low) - 1.0

    def from_unit(self, unit: np.ndarray) -> np.ndarray:
        """The GAN's ``[-1, 1]`` -> goal coordinates."""
        return self.low + (np.asarray(unit, dtype=np.float64) + 1.0) * 0.5 * (self.high - self.low)

    def _finish(self, goals: np.ndarray) -> np.ndarray:
        g = np.clip(goals, self.low, self.high)
        return np.rint(g) if self.round_goals else g

    # ------------------------------------------------------------------ rounds
    def _pretrain(self) -> bool:
        if self.pretrain == "uniform":   # no stored states needed
            unit = self.rng.uniform(-1.0, 1.0, size=(self.pretrain_samples, len(self.low)))
            self.gan.train(unit, np.ones(len(unit)), *self.pretrain_iters)
            self.pretrained = True
            return True
        if self.source is None:
            return False
        _obs, ags = self.source()
        if len(ags) < self.pretrain_after:
            return False
        pick = self.rng.integers(len(ags), size=min(self.pretrain_samples, len(ags)))
        unit = self.to_unit(np.asarray(ags[pick], dtype=np.float64))
        self.gan.train(unit, np.ones(len(unit)), *self.pretrain_iters)
        self.pretrained = True
        return True

    def _end_round(self) -> None:
        """Label the round's goals, train the GAN on them, keep the GOID ones for replay."""
        if len(self.goals) == 0:
            return
        rates = self.successes.mean(axis=1)
        labels = goid_labels(rates, self.r_min, self.r_max)
        self.labelled = [*self.labelled, (self.to_unit(self.goals), labels)][-self.label_rounds:]
        goals_unit = np.concatenate([g for g, _ in self.labelled])
        labels_all = np.concatenate([y for _, y in self.labelled])
        skip = not self.train_without_goid and not labels_all.any()
        loss_d, loss_g = (float("nan"), float("nan")) if skip else \
            self.gan.train(goals_unit, labels_all, *self.gan_iters)
        self.collection.add(self.goals[labels == 1])
        self.rounds += 1
        self.stats.update(round_stats(rates, self.r_min, self.r_max))
        self.stats.update({"goal/gan_goals": float(len(labels_all)),
                           "goal/gan_skipped": float(skip),
                           "goal/gan_loss_d": loss_d, "goal/gan_loss_g": loss_g,
                           "goal/replay_goals": float(len(self.collection)),
                           "goal/rounds": float(self.rounds)})

    def _new_round(self) -> None:
        n_old = self.old_goals if len(self.collection) else 0
        n_new = self.new_goals + self.old_goals - n_old
        noise = self.rng.normal(0.0, self.goal_noise, size=(n_new, len(self.low)))
        scale = self.input_noise_scale()
        new = self.from_unit(self.gan.sample(n_new, scale)) + noise
        parts = [new]
        if n_old:
            parts.append(self.collection.sample(n_old, self.rng))
        self.goals = self._finish(np.concatenate(parts, axis=0))
        self.successes = np.zeros((len(self.goals), self.attempts))
        self.n_replayed = n_old
        self.episode = 0
        # how far apart the round's goals are (a collapsed generator shows as ~goal_noise)
        self.stats["goal/round_spread"] = float(self.goals.std(axis=0).mean())
        self.stats["goal/input_noise"] = scale

    def input_noise_scale(self) -> float:
        """Std of the generator's input noise for the next round: ``wide_noise`` in the first
        round after pretraining, falling linearly to 1 at round ``wide_rounds``, then 1.

        E.g. ``wide_noise=3, wide_rounds=4``: rounds 0, 1, 2, 3, 4 use 3, 2.5, 2, 1.5, 1.
        """
        frac = min(self.rounds / self.wide_rounds, 1.0)
        return float(self.wide_noise + (1.0 - self.wide_noise) * frac)

    def choose(self, observation: dict[str, np.ndarray]) -> np.ndarray:
        self.stats = {}
        self.current = None
        if not self.pretrained and not self._pretrain():
            return observation["desired_goal"]   # nothing stored yet: the env's own goal
        if self.episode >= len(self.goals) * self.attempts:
            self._end_round()
            self._new_round()
        self.current = self.episode % len(self.goals)   # round-robin over the round's goals
        self.stats["goal/from_replay"] = float(self.current >= len(self.goals) - self.n_replayed)
        return self.goals[self.current]

    def episode_end(self, info: dict[str, Any]) -> None:
        if self.current is None:
            return
        attempt = self.episode // len(self.goals)
        self.successes[self.current, attempt] = reached(info, self.label_reached)
        self.episode += 1
