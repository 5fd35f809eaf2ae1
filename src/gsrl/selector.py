"""Attention group selector of GSRL (Sec. 3.1 "Attention Strategy", Eq. 2, 3, 5).

Each episode the boundary is split into ``N`` groups (:mod:`gsrl.core.groups`), each described
by a feature vector ``x_n`` (:func:`gsrl.core.groups.group_features`). The selector scores them:

- linear embedding ``F = W x + b`` in ``R^{N x d}`` (the learned group embeddings);
- self-attention with ``Q = K = V = F`` (Eq. 2): ``ATT = softmax(F F^T / sqrt(N)) F``;
- an MLP with ReLU mapping each row of ``ATT`` to a score, then a sigmoid (Eq. 3);
- the selected group ``C_ATT`` is the argmax (Eq. 3), epsilon-greedy while labels are few.

It is trained in hindsight (Alg. 1 line 18) on multi-hot labels ``y`` (every group containing
``g_e^*``, :func:`gsrl.core.hindsight.group_label`) with Eq. (5):
``L = sum_n (y_n - sigmoid(score_n))^2 + alpha * ||phi||^2`` (mean over a minibatch drawn from a
small FIFO buffer of past (features, label) pairs), Adam, lr 1e-3.

Implementation details (listed in ``docs/implementation_details.md``):

- Inputs are standardised per feature with running mean/std over every group row passed to
  :meth:`GroupSelector.add_label` (raw values ``V(s)`` are O(-1/(1-gamma)) while other features
  are O(1)); before the first label the normaliser is the identity.
- Epsilon schedule: ``eps(k) = max(eps_end, eps_start - (eps_start - eps_end) * k / K)`` with
  ``k`` the number of labels seen and ``K = eps_decay_labels`` (linear, 1.0 -> 0.05 over the
  first 50 labels by default, then constant).
- ``alpha * ||phi||^2`` sums the squares of all parameters (weights and biases).
- Samples with different ``N`` are padded and masked, so ``N`` may vary between samples.
"""

from __future__ import annotations

import copy
import math
from collections import deque
from typing import Any

import numpy as np
import torch
from torch import nn

__all__ = ["AttentionScorer", "GroupSelector"]


class AttentionScorer(nn.Module):
    """Score network of Eq. (2)-(3): embedding, self-attention, ReLU MLP (logits, no sigmoid).

    :param n_features: feature dimension ``F`` of a group.
    :param embed_dim: embedding dimension ``d``.
    :param hidden: MLP hidden width.
    """

    def __init__(self, n_features: int, embed_dim: int = 32, hidden: int = 64) -> None:
        super().__init__()
        self.embed = nn.Linear(n_features, embed_dim)
        self.mlp = nn.Sequential(nn.Linear(embed_dim, hidden), nn.ReLU(), nn.Linear(hidden, 1))

    def attention(self, x: torch.Tensor, mask: torch.Tensor | None = None) -> torch.Tensor:
        """``ATT = softmax(F F^T / sqrt(N)) F`` with ``F = embed(x)`` (Eq. 2, ``Q = K = V = F``).

        :param x: group features ``(B, N, F)`` (or ``(N, F)``).
        :param mask: bool ``(B, N)``, ``True`` for real groups (padding is ``False``); the
            ``sqrt(N)`` uses each sample's real ``N``.
        :returns: ``(B, N, d)`` (or ``(N, d)``).
        """
        f = self.embed(x)
        logits = f @ f.transpose(-1, -2)
        if mask is None:
            logits = logits / math.sqrt(x.shape[-2])
        else:
            n = mask.sum(-1, keepdim=True).clamp(min=1).to(f.dtype)  # (B, 1)
            logits = logits / n.sqrt().unsqueeze(-1)
            logits = logits.masked_fill(~mask.unsqueeze(-2), float("-inf"))
        return torch.softmax(logits, dim=-1) @ f

    def forward(self, x: torch.Tensor, mask: torch.Tensor | None = None) -> torch.Tensor:
        """Score logits ``MLP(ATT(x))``, shape ``(B, N)`` (or ``(N,)``); Eq. (3) adds sigmoid."""
        return self.mlp(self.attention(x, mask)).squeeze(-1)


class GroupSelector:
    """Learned group selector ``C_ATT`` (Eq. 2, 3) trained with hindsight labels (Eq. 5).

    :param n_features: number of features per group (``gsrl.core.N_GROUP_FEATURES``).
    :param embed_dim: embedding dimension ``d`` of Eq. (2).
    :param hidden: hidden width of the scoring MLP.
    :param lr: Adam learning rate (App. F.3: 1e-3).
    :param l2: ``alpha`` of Eq. (5).
    :param buffer_size: FIFO capacity of (features, label) pairs.
    :param batch_size: minibatch size per :meth:`train_step`.
    :param eps_start: epsilon with no labels.
    :param eps_end: final epsilon.
    :param eps_decay_labels: labels over which epsilon decays linearly to ``eps_end``.
    :param seed: seeds the network initialisation (without touching torch's global RNG) and the
        selector's own numpy Generator (epsilon-greedy and minibatch sampling).
    """

    def __init__(
        self,
        n_features: int,
        embed_dim: int = 32,
        hidden: int = 64,
        lr: float = 1e-3,
        l2: float = 1e-4,
        buffer_size: int = 256,
        batch_size: int = 32,
        eps_start: float = 1.0,
        eps_end: float = 0.05,
        eps_decay_labels: int = 50,
        seed: int | None = None,
    ) -> None:
        if n_features < 1 or buffer_size < 1 or batch_size < 1:
            raise ValueError("n_features, buffer_size and batch_size must be >= 1")
        if not 0.0 <= eps_end <= eps_start <= 1.0:
            raise ValueError(f"need 0 <= eps_end <= eps_start <= 1, got {eps_end}, {eps_start}")
        if eps_decay_labels < 0:
            raise ValueError(f"eps_decay_labels must be >= 0, got {eps_decay_labels}")
        self.n_features = int(n_features)
        self.l2 = float(l2)
        self.batch_size = int(batch_size)
        self.eps_start = float(eps_start)
        self.eps_end = float(eps_end)
        self.eps_decay_labels = int(eps_decay_labels)
        if seed is None:
            self.net = AttentionScorer(n_features, embed_dim, hidden)
        else:
            with torch.random.fork_rng(devices=[]):
                torch.manual_seed(seed)
                self.net = AttentionScorer(n_features, embed_dim, hidden)
        self.optimizer = torch.optim.Adam(self.net.parameters(), lr=lr)
        self.rng = np.random.default_rng(seed)
        self._xs: deque[np.ndarray] = deque(maxlen=int(buffer_size))
        self._ys: deque[np.ndarray] = deque(maxlen=int(buffer_size))
        self.n_labels = 0
        # Running feature statistics (Chan et al. parallel update) over group rows.
        self._count = 0
        self._mean = np.zeros(self.n_features)
        self._m2 = np.zeros(self.n_features)
        self._hits: deque[float] = deque(maxlen=100)

    # ------------------------------------------------------------------ schedule
    @property
    def epsilon(self) -> float:
        """Current epsilon: linear in the number of labels seen (module docstring)."""
        if self.eps_decay_labels == 0:
            return self.eps_end
        frac = min(self.n_labels / self.eps_decay_labels, 1.0)
        return self.eps_start - (self.eps_start - self.eps_end) * frac

    # ------------------------------------------------------------------ inference
    def _normalise(self, x: np.ndarray) -> np.ndarray:
        if self._count < 2:
            return x
        std = np.sqrt(self._m2 / self._count)
        return (x - self._mean) / np.maximum(std, 1e-3)

    def _check(self, features: np.ndarray) -> np.ndarray:
        x = np.asarray(features, dtype=np.float64)
        if x.ndim != 2 or x.shape[1] != self.n_features or x.shape[0] < 1:
            raise ValueError(f"features must be (N >= 1, {self.n_features}), got {x.shape}")
        return x

    def scores(self, features: np.ndarray) -> np.ndarray:
        """``sigmoid(MLP(ATT(x)))`` of Eq. (3) for each group.

        :param features: ``(N, n_features)``.
        :returns: float64 scores ``(N,)`` in ``(0, 1)``.
        """
        x = torch.as_tensor(self._normalise(self._check(features)), dtype=torch.float32)
        with torch.no_grad():
            return torch.sigmoid(self.net(x)).double().numpy()

    def select(self, features: np.ndarray) -> int:
        """``C_ATT`` of Eq. (3): argmax score, or a uniformly random group with prob. epsilon.

        :param features: ``(N, n_features)``.
        :returns: the selected group index in ``[0, N)``.
        """
        x = self._check(features)
        if self.rng.random() < self.epsilon:
            return int(self.rng.integers(x.shape[0]))
        return int(np.argmax(self.scores(x)))

    # ------------------------------------------------------------------ learning
    def add_label(
        self, features: np.ndarray, label: np.ndarray, selected: int | None = None
    ) -> None:
        """Store a hindsight (features, multi-hot label) pair (Alg. 1 line 17).

        :param features: the episode's group features ``(N, n_features)``.
        :param label: multi-hot ``(N,)`` (:func:`gsrl.core.hindsight.group_label`).
        :param selected: the group the selector chose that episode; if given, :attr:`hit_rate`
            records whether it contained ``g_e^*``.
        """
        x = self._check(features)
        y = np.asarray(label, dtype=np.float64).ravel()
        if y.shape != (x.shape[0],):
            raise ValueError(f"label must have shape ({x.shape[0]},), got {y.shape}")
        self._xs.append(x.astype(np.float32))
        self._ys.append(y.astype(np.float32))
        self.n_labels += 1
        if selected is not None:
            self._hits.append(float(y[int(selected)] > 0))
        # Parallel (Chan) update of the running mean / M2 with the N rows of x.
        n_b = x.shape[0]
        mean_b = x.mean(0)
        m2_b = ((x - mean_b) ** 2).sum(0)
        n_a = self._count
        delta = mean_b - self._mean
        tot = n_a + n_b
        self._mean = self._mean + delta * n_b / tot
        self._m2 = self._m2 + m2_b + delta**2 * n_a * n_b / tot
        self._count = tot

    @property
    def n_stored(self) -> int:
        """Number of (features, label) pairs in the FIFO buffer."""
        return len(self._xs)

    @property
    def hit_rate(self) -> float:
        """Fraction of the last (up to 100) labelled selections whose group held ``g_e^*``.

        ``nan`` before any :meth:`add_label` call with ``selected``.
        """
        return float(np.mean(self._hits)) if self._hits else float("nan")

    def _batch(self, idx: np.ndarray) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        xs = [self._xs[i] for i in idx]
        ys = [self._ys[i] for i in idx]
        n_max = max(x.shape[0] for x in xs)
        if all(x.shape[0] == n_max for x in xs):  # the usual case: N fixed per run
            xb = self._normalise(np.stack(xs).astype(np.float64)).astype(np.float32)
            mb = np.ones(xb.shape[:2], dtype=np.bool_)
            return torch.from_numpy(xb), torch.from_numpy(np.stack(ys)), torch.from_numpy(mb)
        xs = [self._normalise(x.astype(np.float64)) for x in xs]
        xb = np.zeros((len(xs), n_max, self.n_features), dtype=np.float32)
        yb = np.zeros((len(xs), n_max), dtype=np.float32)
        mb = np.zeros((len(xs), n_max), dtype=np.bool_)
        for b, (x, y) in enumerate(zip(xs, ys, strict=True)):
            xb[b, : x.shape[0]] = x
            yb[b, : y.shape[0]] = y
            mb[b, : x.shape[0]] = True
        return torch.from_numpy(xb), torch.from_numpy(yb), torch.from_numpy(mb)

    def loss(self, x: torch.Tensor, y: torch.Tensor, mask: torch.Tensor) -> torch.Tensor:
        """Eq. (5): batch mean of ``sum_n (y_n - sigmoid(score_n))^2`` + ``alpha ||phi||^2``.

        :param x: ``(B, N, F)`` normalised features.
        :param y: ``(B, N)`` labels.
        :param mask: ``(B, N)`` bool, ``True`` for real groups.
        :returns: scalar loss.
        """
        p = torch.sigmoid(self.net(x, mask))
        se = ((y - p) ** 2 * mask).sum(-1).mean()
        reg = sum((w**2).sum() for w in self.net.parameters())
        return se + self.l2 * reg

    def train_step(self, n_steps: int = 1) -> float:
        """Adam steps on Eq. (5) over minibatches from the label buffer (Alg. 1 line 18).

        :param n_steps: number of gradient steps.
        :returns: mean loss over the steps, ``nan`` if the buffer is empty.
        """
        n = len(self._xs)
        if n == 0 or n_steps < 1:
            return float("nan")
        total = 0.0
        for _ in range(n_steps):
            idx = self.rng.choice(n, size=min(self.batch_size, n), replace=False)
            x, y, mask = self._batch(idx)
            loss = self.loss(x, y, mask)
            self.optimizer.zero_grad()
            loss.backward()
            self.optimizer.step()
            total += float(loss.detach())
        return total / n_steps

    # ------------------------------------------------------------------ persistence
    def state_dict(self) -> dict[str, Any]:
        """Snapshot: torch state dicts plus plain arrays/lists/scalars (a deep copy, so later
        training does not change it)."""
        return {
            "net": copy.deepcopy(self.net.state_dict()),
            "optimizer": copy.deepcopy(self.optimizer.state_dict()),
            "xs": [x.copy() for x in self._xs],
            "ys": [y.copy() for y in self._ys],
            "n_labels": self.n_labels,
            "norm_count": self._count,
            "norm_mean": self._mean.copy(),
            "norm_m2": self._m2.copy(),
            "hits": list(self._hits),
            "rng": self.rng.bit_generator.state,
        }

    def load_state_dict(self, state: dict[str, Any]) -> None:
        """Restore from :meth:`state_dict` (same constructor arguments assumed)."""
        self.net.load_state_dict(state["net"])
        self.optimizer.load_state_dict(state["optimizer"])
        self._xs.clear()
        self._ys.clear()
        self._xs.extend(np.asarray(x, dtype=np.float32) for x in state["xs"])
        self._ys.extend(np.asarray(y, dtype=np.float32) for y in state["ys"])
        self.n_labels = int(state["n_labels"])
        self._count = int(state["norm_count"])
        self._mean = np.asarray(state["norm_mean"], dtype=np.float64).copy()
        self._m2 = np.asarray(state["norm_m2"], dtype=np.float64).copy()
        self._hits.clear()
        self._hits.extend(float(h) for h in state["hits"])
        self.rng.bit_generator.state = state["rng"]
