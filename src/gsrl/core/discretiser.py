"""K-bins discretisation of the goal space into integer graph cells.

GSRL builds its state-transition graph over a discrete space: continuous achieved goals are mapped
to cells by uniform K-bins discretisation (Sec. 4 "Impact of Discretization", App. F.3: K = 20).
This module is the ``phi`` of docs/design.md, "How we read the paper": ``phi(ag) -> cell id``.

Cell ids are **C order (row-major)**, exactly :func:`numpy.ravel_multi_index` with
``dims = bins``: the last goal dimension varies fastest,

    id = ((idx_0 * K_1 + idx_1) * K_2 + idx_2) ...   e.g. 2-D, K = 20: id = 20 * idx_x + idx_y,

so a per-cell array ``a`` of length ``n_cells`` reshapes to the grid with ``a.reshape(bins)``
(``a.reshape(K_x, K_y)[ix, iy]``) for plotting.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

__all__ = ["UniformDiscretiser"]

_INT64_MAX = np.iinfo(np.int64).max


class UniformDiscretiser:
    """Uniform K-bins discretiser ``phi`` (Sec. 4 "Impact of Discretization", App. F.3).

    Each goal dimension ``i`` is cut into ``bins[i]`` equal bins over ``[low[i], high[i]]``.
    Values outside the bounds are clipped into them; a value exactly at ``high`` falls in the
    last bin. Bin index ``idx_i = min(floor((x_i - low_i) * K_i / (high_i - low_i)), K_i - 1)``
    (computed in this order so that points on bin edges such as ``0.75`` for ``[0, 15]`` and
    ``K = 20`` land exactly in bin 1). Cell ids are C-order (row-major) flattenings of the bin
    indices, see the module docstring.

    For discrete-state envs with integer coordinates ``0 .. W-1`` per axis, ``low = -0.5``,
    ``high = W - 0.5``, ``bins = W`` gives one cell per state (:meth:`exact_grid`).

    :param low: lower bounds of the goal space, shape ``(d,)`` (or a scalar for ``d = 1``).
    :param high: upper bounds, same shape as ``low``; ``low < high`` element-wise.
    :param bins: K, the number of bins per dimension: an int (same K for every dimension) or a
        sequence of ``d`` ints, each ``>= 2``. Default 20 (App. F.3).
    :raises ValueError: on non-finite or mismatched bounds, ``low >= high``, or a bad ``bins``.
    """

    def __init__(
        self,
        low: float | Sequence[float] | np.ndarray,
        high: float | Sequence[float] | np.ndarray,
        bins: int | Sequence[int] | np.ndarray = 20,
    ) -> None:
        low_a = np.atleast_1d(np.asarray(low, dtype=np.float64))
        high_a = np.atleast_1d(np.asarray(high, dtype=np.float64))
        if low_a.ndim != 1 or high_a.ndim != 1 or low_a.shape != high_a.shape:
            raise ValueError(
                f"low and high must be 1-D with the same shape, got {low_a.shape} and "
                f"{high_a.shape}"
            )
        if low_a.size == 0:
            raise ValueError("low and high must have at least one dimension, got shape (0,)")
        if not (np.isfinite(low_a).all() and np.isfinite(high_a).all()):
            raise ValueError(f"low and high must be finite, got low={low_a}, high={high_a}")
        if not (low_a < high_a).all():
            raise ValueError(f"need low < high in every dimension, got low={low_a}, high={high_a}")
        d = low_a.size
        bins_a = _validate_bins(bins, d)
        n_cells = math.prod(int(k) for k in bins_a)
        if n_cells > _INT64_MAX:
            raise ValueError(f"bins={bins_a.tolist()} gives {n_cells} cells, more than int64 holds")

        self.low: np.ndarray = low_a
        self.high: np.ndarray = high_a
        self.bins: np.ndarray = bins_a
        self._n_cells = n_cells
        self._range = high_a - low_a
        self._kmax = bins_a - 1
        # C-order strides: stride[i] = prod(bins[i+1:]).
        strides = np.ones(d, dtype=np.int64)
        for i in range(d - 2, -1, -1):
            strides[i] = strides[i + 1] * bins_a[i + 1]
        self._strides = strides
        for arr in (self.low, self.high, self.bins, self._strides):
            arr.setflags(write=False)

    # ------------------------------------------------------------------ constructors
    @classmethod
    def exact_grid(cls, shape: int | Sequence[int]) -> UniformDiscretiser:
        """Discretiser giving one cell per integer grid state (discrete-state envs).

        A grid of shape ``(W_0, ..., W_{d-1})`` with integer coordinates ``0 .. W_i - 1`` maps
        coordinate ``c`` to bin ``c`` exactly: ``low = -0.5``, ``high = W - 0.5``, ``bins = W``.

        :param shape: grid size per dimension, each ``>= 2``.
        :returns: the discretiser.
        """
        shape_a = _validate_bins(shape, np.atleast_1d(np.asarray(shape)).size)
        return cls(low=-0.5 * np.ones(shape_a.size), high=shape_a - 0.5, bins=shape_a)

    # ------------------------------------------------------------------ properties
    @property
    def dim(self) -> int:
        """Number of goal dimensions ``d``."""
        return int(self.low.size)

    @property
    def n_cells(self) -> int:
        """Number of cells ``prod_i K_i``; ids are ``0 .. n_cells - 1``."""
        return self._n_cells

    @property
    def bin_width(self) -> np.ndarray:
        """Bin width per dimension ``(high - low) / K``, shape ``(d,)``."""
        return self._range / self.bins

    # ------------------------------------------------------------------ mapping
    def cell_index(self, x: np.ndarray | Sequence[float]) -> np.ndarray:
        """Per-dimension bin indices of goal point(s).

        :param x: a point ``(d,)`` or points ``(n, d)``.
        :returns: int64 bin indices of the same shape, each in ``[0, K_i - 1]``.
        :raises ValueError: if the last axis is not ``d`` or a value is not finite.
        """
        xa = np.asarray(x, dtype=np.float64)
        if xa.ndim not in (1, 2) or xa.shape[-1] != self.low.size:
            raise ValueError(f"expected shape ({self.dim},) or (n, {self.dim}), got {xa.shape}")
        if not np.isfinite(xa).all():
            raise ValueError(f"goal contains non-finite values: {xa}")
        # Multiply by K before dividing by the range: edges like 0.75 * 20 / 15 are exact.
        idx = np.floor((xa - self.low) * self.bins / self._range)
        return np.clip(idx, 0, self._kmax).astype(np.int64)

    def __call__(self, x: np.ndarray | Sequence[float]) -> int | np.ndarray:
        """``phi(x)``: cell id(s) of goal point(s).

        :param x: a point ``(d,)`` or points ``(n, d)``.
        :returns: a Python ``int`` for one point, an int64 array ``(n,)`` for a batch.
        """
        idx = self.cell_index(x)
        ids = idx @ self._strides
        if idx.ndim == 1:
            return int(ids)
        return ids.astype(np.int64, copy=False)

    def cell_centre(self, ids: int | np.ndarray | Sequence[int]) -> np.ndarray:
        """Centre point(s) of cell(s), the inverse of :meth:`__call__` up to the bin width.

        :param ids: a cell id or an int array of ids of any shape ``S``.
        :returns: float64 centres of shape ``S + (d,)``.
        :raises ValueError: if an id is outside ``[0, n_cells)``.
        """
        ids_a = np.asarray(ids, dtype=np.int64)
        if ids_a.size and (ids_a.min() < 0 or ids_a.max() >= self._n_cells):
            raise ValueError(f"cell ids must be in [0, {self._n_cells}), got {ids_a}")
        idx = np.stack(np.unravel_index(ids_a, tuple(int(k) for k in self.bins)), axis=-1)
        return self.low + (idx + 0.5) * self.bin_width

    def max_degree(self, max_step: float | Sequence[float] | np.ndarray) -> int:
        """``|A|`` for continuous actions: the number of cells one step can reach (Def. 1).

        A step moving at most ``max_step`` along axis ``i`` crosses at most
        ``c_i = ceil(max_step_i / bin_width_i)`` bin edges either way, so it reaches at most
        ``2 c_i + 1`` bins on that axis (capped at ``K_i``) and
        ``prod_i min(2 c_i + 1, K_i)`` cells (docs/design.md, "How we read the paper").
        Example: the 15x15 maze with K = 20 has bins of 0.75; steps of up to 1 per axis give
        ``5^2 = 25``.

        :param max_step: largest displacement of the achieved goal per env step, per axis
            (scalar or ``(d,)``), ``> 0``.
        :returns: the maximum out-degree.
        :raises ValueError: if ``max_step`` is not positive and finite or has the wrong shape.
        """
        step = np.asarray(max_step, dtype=np.float64)
        if step.ndim > 1 or (step.ndim == 1 and step.size != self.dim):
            raise ValueError(f"max_step must be a scalar or shape ({self.dim},), got {step.shape}")
        if not (np.isfinite(step).all() and (step > 0).all()):
            raise ValueError(f"max_step must be positive and finite, got {max_step}")
        per_dim = 2 * np.ceil(step / self.bin_width).astype(np.int64) + 1
        per_dim = np.minimum(np.broadcast_to(per_dim, (self.dim,)), self.bins)
        return math.prod(int(k) for k in per_dim)

    def __repr__(self) -> str:
        return (
            f"UniformDiscretiser(low={self.low.tolist()}, high={self.high.tolist()}, "
            f"bins={self.bins.tolist()})"
        )


def _validate_bins(bins: int | Sequence[int] | np.ndarray, d: int) -> np.ndarray:
    """Check K (one int or one per dimension) and return it as an int64 array ``(d,)``."""
    arr = np.atleast_1d(np.asarray(bins))
    if arr.ndim != 1 or arr.size not in (1, d):
        raise ValueError(f"bins must be an int or {d} ints, got {bins!r}")
    if arr.dtype == np.bool_ or not (
        np.issubdtype(arr.dtype, np.integer)
        or (
            np.issubdtype(arr.dtype, np.floating)
            and bool(np.isfinite(arr).all())
            and bool(np.all(arr == np.round(arr)))
        )
    ):
        raise ValueError(f"bins must be integers, got {bins!r}")
    arr = arr.astype(np.int64)
    if (arr < 2).any():
        raise ValueError(f"bins must be >= 2, got {bins!r}")
    return np.broadcast_to(arr, (d,)).copy()
