"""The state of a batch of FORM searches (paper Eq. 27) as arrays.

A *lane* is one start of one problem: lane ``l = k * S + i`` is start ``i`` of problem
``k`` (``S = 1 + multistart``). Every quantity of the iteration is an array with the
lanes on its leading axis, so that one round advances all of them with array operations.

Each active lane has one outstanding *request*, the points it needs next: ``n_head``
head points (the centre of a stencil, a projection point or line-search trial points)
followed, when ``stencil`` is set, by the finite-difference stencil around ``base``
(``base + h_i e_i``, then ``base - h_i e_i`` for central differences). ``phase`` says
what the values will be used for.
"""

from __future__ import annotations

import numpy as np

__all__ = ["Lanes", "GRADIENT", "PROJECTION", "TRIAL", "LS_PROJECTION", "DONE", "row_norms", "row_dots",
           "py_max", "py_min", "some", "every", "stencil_points"]

#: phases of a lane: what its outstanding request is for
GRADIENT, PROJECTION, TRIAL, LS_PROJECTION, DONE = range(5)


def row_dots(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Row-wise dot products, bit for bit those of ``a[l] @ b[l]`` (numpy's vecdot runs the
    same BLAS dot kernel per row; an einsum or a summed product sums in another order)."""
    return np.vecdot(a, b)


def row_norms(a: np.ndarray) -> np.ndarray:
    """Row-wise Euclidean norms, bit for bit those of ``np.linalg.norm(a[l])``."""
    return np.sqrt(np.vecdot(a, a))


def py_max(a, b) -> np.ndarray:
    """Element-wise ``max(a, b)`` as Python computes it (``b`` only if ``b > a``)."""
    return np.where(np.greater(b, a), b, a)


def py_min(a, b) -> np.ndarray:
    """Element-wise ``min(a, b)`` as Python computes it (``b`` only if ``b < a``)."""
    return np.where(np.less(b, a), b, a)


def some(mask: np.ndarray) -> bool:
    """Whether any of ``mask`` is set (count_nonzero costs a fifth of ``mask.any()`` on
    arrays of a few dozen lanes)."""
    return np.count_nonzero(mask) > 0


def every(mask: np.ndarray) -> bool:
    """Whether all of ``mask`` is set."""
    return np.count_nonzero(mask) == mask.size


def stencil_points(base: np.ndarray, h: np.ndarray) -> np.ndarray:
    """``(m, 2 dim, dim)``: ``base + h_i e_i`` for i < dim, then ``base - h_i e_i``."""
    m, dim = base.shape
    steps = np.zeros((m, dim, dim))
    steps[:, np.arange(dim), np.arange(dim)] = h
    return np.concatenate([base[:, None, :] + steps, base[:, None, :] - steps], axis=1)


class Lanes:
    """Every lane's iterate, current iteration, line search, request and outcome."""

    def __init__(self, starts: np.ndarray, central: bool, max_head: int):
        K, S, dim = starts.shape
        L = K * S
        self.K, self.S, self.dim, self.L = K, S, dim, L
        self.problem = np.repeat(np.arange(K), S)
        self.start = np.tile(np.arange(S), K)
        # the iterate, and the scaled g(0) and tolerance scale of its problem
        self.u = starts.reshape(L, dim).astype(float)
        self.gu = np.full(L, np.nan)
        self.gu_known = np.zeros(L, bool)
        self.g0 = np.full(L, np.nan)
        self.scale = np.ones(L)
        self.central = np.full(L, central)
        self.lam_prev = np.ones(L)
        self.iterations = np.zeros(L, int)
        # the last iterate whose gradient was evaluated: a stopped lane's answer
        self.last_u = np.full((L, dim), np.nan)
        self.last_g = np.full(L, np.nan)
        self.has_last = np.zeros(L, bool)
        self.alpha = np.full((L, dim), np.nan)
        self.has_alpha = np.zeros(L, bool)
        self._history: list[tuple[np.ndarray, np.ndarray, np.ndarray]] = []
        self._init_iteration(L, dim)
        self._init_request(L, dim, max_head)

    def _init_iteration(self, L: int, dim: int) -> None:
        """The current iteration (set by the gradient step) and its merit line search."""
        self.grad = np.zeros((L, dim))
        self.gnorm = np.zeros(L)
        self.unorm = np.zeros(L)
        self.on_surface = np.zeros(L, bool)
        self.misalign = np.zeros(L)
        self.can_project = np.zeros(L, bool)
        self.d = np.zeros((L, dim))
        self.c = np.zeros(L)
        self.m0 = np.zeros(L)
        self.slope = np.zeros(L)
        self.lam = np.ones(L)
        self.dnorm = np.zeros(L)
        self.trials = np.zeros(L, int)
        self.accepted = np.zeros(L, bool)
        self.g_before = np.zeros(L)
        # a stencil evaluated with an accepted point (speculative): the next gradient's
        self.ahead = np.zeros(L, bool)
        self.ahead_central = np.zeros(L, bool)
        self.ahead_h = np.zeros((L, dim))
        self.ahead_vals = np.zeros((L, 2 * dim))

    def _init_request(self, L: int, dim: int, max_head: int) -> None:
        """The request, the values it got, and the outcome with the numbers of its message."""
        self.phase = np.full(L, GRADIENT)
        self.n_head = np.zeros(L, int)
        self.head = np.zeros((L, max_head, dim))
        self.lams = np.zeros((L, max_head))
        self.stencil = np.zeros(L, bool)
        self.base = np.zeros((L, dim))
        self.h = np.zeros((L, dim))
        self.head_vals = np.full((L, max_head), np.nan)
        self.stencil_vals = np.full((L, 2 * dim), np.nan)
        self.status = np.full(L, -1)
        self.note_iteration = np.zeros(L, int)
        self.note_u = np.zeros((L, dim))
        self.note_g = np.full(L, np.nan)
        self.note_x = np.full(L, np.nan)
        self.note_y = np.full(L, np.nan)
        self.note_n = np.zeros(L, int)
        self.note_flag = np.zeros(L, bool)

    def stencil_rows(self, idx: np.ndarray) -> np.ndarray:
        """Rows of the stencil of each lane in ``idx`` (``dim`` forward, ``2 dim`` central)."""
        return self.stencil[idx] * self.dim * (1 + self.central[idx])

    def finish(self, idx: np.ndarray, status: int, *, u=None, g=None, x=None, y=None, n=None, flag=None) -> None:
        """Lanes ``idx`` stop with ``status``; the keywords are the numbers of its message."""
        if not idx.size:
            return
        self.phase[idx] = DONE
        self.status[idx] = status
        self.note_iteration[idx] = self.iterations[idx]
        for name, value in (("u", u), ("g", g), ("x", x), ("y", y), ("n", n), ("flag", flag)):
            if value is not None:
                getattr(self, "note_" + name)[idx] = value

    def record(self, idx: np.ndarray, u: np.ndarray, gu: np.ndarray) -> None:
        """Append the iterates ``u`` and their values ``gu`` of lanes ``idx`` to their
        histories (kept as they are: the callers pass arrays of their own)."""
        self._history.append((idx, u, gu))

    def history(self, lanes: np.ndarray) -> list[tuple[np.ndarray, np.ndarray]]:
        """For each lane of ``lanes``: its ``(u, g)`` rows in order, as two arrays."""
        if not self._history:
            return [(np.empty((0, self.dim)), np.empty(0)) for _ in lanes]
        lane = np.concatenate([h[0] for h in self._history])
        us = np.concatenate([h[1] for h in self._history])
        gs = np.concatenate([h[2] for h in self._history])
        order = np.argsort(lane, kind="stable")
        lane, us, gs = lane[order], us[order], gs[order]
        lo, hi = np.searchsorted(lane, lanes, "left"), np.searchsorted(lane, lanes, "right")
        return [(us[a:b], gs[a:b]) for a, b in zip(lo, hi)]
