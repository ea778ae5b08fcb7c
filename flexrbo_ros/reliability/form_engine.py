"""The batched FORM engine: all lanes (every start of every problem) advance together,
one call of ``g_batch`` per round, with no Python loop over problems or starts.

A round (:func:`run_rounds`):

1. the evaluation budget of each problem refuses requests in start order
   (:func:`_apply_budget`; a speculative stencil is dropped before its point is);
2. the requests are stacked into one array, problems in increasing k, the starts of a
   problem in order, ``u = 0`` first in a problem's first call when no start is there
   (:func:`_stack`), and ``g_batch`` is called once;
3. the first call fixes each problem's ``g(0)`` and its value scale ``s`` (``g_scale`` or
   the largest finite ``|g|`` of the call): the lanes see ``g / s``, so the iteration is
   the same for ``g`` in any units (:func:`_first_call`);
4. the values advance every lane through the steps of :mod:`flexrbo_ros.reliability.hlrf`
   to its next request or its end (:func:`_advance`).

Each lane's arithmetic is that of one scalar search, so a problem gets the same iterates
solved alone or in a batch.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from flexrbo_ros.reliability.checks import GBatch, limit_state_values
from flexrbo_ros.reliability.form_lanes import (DONE, GRADIENT, LS_PROJECTION, PROJECTION, TRIAL, Lanes,
                                                stencil_points)
from flexrbo_ros.reliability.hlrf import (MAX_LINE_SEARCH, continue_line_search, end_line_search, gradient_step,
                                          hlrf_step, next_gradient, projection_first, receive_projection,
                                          receive_trials, request_gradient, stopping_test)
from flexrbo_ros.reliability.status import FormStatus

if TYPE_CHECKING:
    from flexrbo_ros.reliability.form import FormOptions

__all__ = ["Problems", "run_rounds"]


@dataclass
class Problems:
    """Per-problem counts and the scale of its values (arrays of length K)."""

    used: np.ndarray  # points evaluated
    calls: np.ndarray  # calls of g_batch taken part in
    g0: np.ndarray  # g(0) in g's own units (NaN until known)
    has_g0: np.ndarray
    s: np.ndarray  # the lanes see g / s

    @classmethod
    def empty(cls, K: int) -> "Problems":
        return cls(np.zeros(K, int), np.zeros(K, int), np.full(K, np.nan), np.zeros(K, bool), np.ones(K))


def run_rounds(g_batch: GBatch, starts: np.ndarray, opt: FormOptions) -> tuple[Lanes, Problems]:
    """Run the FORM searches from ``starts`` ``(K, S, dim)`` (start 0 of each problem its
    primary one) to their ends; returns the lanes and the problems' counts."""
    st = Lanes(starts, opt.fd_scheme == "central", MAX_LINE_SEARCH)
    pb = Problems.empty(st.K)
    away = np.any(starts[:, 0] != 0.0, axis=1)[st.problem] & (st.start == 0)
    request_gradient(st, np.arange(st.L), opt)
    first = True
    while True:
        lead = away & first  # u = 0 goes first in the problem's first call
        active = np.flatnonzero(st.phase != DONE)
        if opt.max_evaluations is not None:
            _apply_budget(st, pb, active, lead, opt.max_evaluations)
            active = active[st.phase[active] != DONE]
        if active.size == 0:
            return st, pb
        with np.errstate(all="ignore"):
            pts, k_index, layout = _stack(st, active, lead[active])
        vals = limit_state_values(g_batch(pts, k_index), len(pts))
        with np.errstate(all="ignore"):
            pb.used += np.bincount(st.problem[active], layout[0], st.K).astype(int)
            pb.calls[st.problem[active]] += 1  # once per problem: a fancy += adds once per index
            if first:
                _first_call(st, pb, active, vals, k_index, layout[1], opt)
            _unstack(st, active, vals / pb.s[k_index], layout)
            _advance(st, active, opt)
        first = False


def _apply_budget(st: Lanes, pb: Problems, active: np.ndarray, lead: np.ndarray, budget: int) -> None:
    """Each problem's requests in start order: one that would exceed the budget drops its
    speculative stencil if it has one and that is enough, else it ends the lane (BUDGET).
    The starts are taken in order because each one's room depends on those before it."""
    size = np.zeros(st.K, int)
    np.add.at(size, st.problem[active], lead[active])
    for i in range(st.S):
        lanes = active[st.start[active] == i]
        k = st.problem[lanes]
        head = st.n_head[lanes]
        full = head + st.stencil_rows(lanes)
        room = budget - pb.used[k] - size[k]
        alone = (full > room) & st.stencil[lanes] & (st.phase[lanes] != GRADIENT) & (head <= room)
        st.stencil[lanes[alone]] = False
        refused = (full > room) & ~alone
        st.finish(lanes[refused], FormStatus.BUDGET,
                  n=np.where(st.phase[lanes] == GRADIENT, full, head)[refused])
        size[k[~refused]] += np.where(alone, head, full)[~refused]


def _stack(st: Lanes, lanes: np.ndarray, lead: np.ndarray):
    """The points of the lanes' requests, stacked in lane order: ``(points, k_index,
    layout)``, where the layout says which rows are whose."""
    dim = st.dim
    n_head, n_sten = st.n_head[lanes], st.stencil_rows(lanes)
    width = int(n_head.max())
    rows = lead + n_head + n_sten
    at = np.cumsum(rows) - rows  # each lane's first row
    pts = np.empty((int(rows.sum()), dim))
    pts[at[lead]] = 0.0
    head_pos = (at + lead)[:, None] + np.arange(width)
    head_ok = np.arange(width) < n_head[:, None]
    pts[head_pos[head_ok]] = st.head[lanes, :width][head_ok]
    sten_pos = (at + lead + n_head)[:, None] + np.arange(2 * dim)
    sten_ok = np.arange(2 * dim) < n_sten[:, None]
    with_sten = n_sten > 0
    pts[sten_pos[sten_ok]] = stencil_points(st.base[lanes[with_sten]], st.h[lanes[with_sten]])[sten_ok[with_sten]]
    return pts, np.repeat(st.problem[lanes], rows), (rows, at, head_pos, head_ok, sten_pos, sten_ok)


def _unstack(st: Lanes, lanes: np.ndarray, vals: np.ndarray, layout) -> None:
    """Each lane's head and stencil values (NaN where it asked for none)."""
    _, _, head_pos, head_ok, sten_pos, sten_ok = layout
    padded = np.append(vals, np.nan)
    st.head_vals[lanes, :head_ok.shape[1]] = padded[np.where(head_ok, head_pos, len(vals))]
    st.stencil_vals[lanes] = padded[np.where(sten_ok, sten_pos, len(vals))]


def _first_call(st: Lanes, pb: Problems, lanes: np.ndarray, vals: np.ndarray, k_index: np.ndarray,
                at: np.ndarray, opt: FormOptions) -> None:
    """``g(0)`` (the first row of each problem, ``u = 0`` either way) and the scale ``s``:
    ``g_scale``, else the largest finite ``|g|`` of the call (1 if none); the lanes'
    tolerance scale is then 1 (``g_scale / s``) or their own ``|g(0)| / s``."""
    primary = st.start[lanes] == 0
    k = st.problem[lanes[primary]]
    pb.g0[k], pb.has_g0[k] = vals[at[primary]], True
    largest = np.zeros(st.K)
    np.maximum.at(largest, k_index, np.where(np.isfinite(vals), np.abs(vals), 0.0))
    pb.s[k] = opt.g_scale if opt.g_scale is not None else np.where(largest[k] > 0.0, largest[k], 1.0)
    g0 = pb.g0[st.problem] / pb.s[st.problem]
    st.g0[:] = g0
    st.scale[:] = 1.0 if opt.g_scale is not None else np.where(g0 != 0.0, np.abs(g0), 1.0)


def _advance(st: Lanes, lanes: np.ndarray, opt: FormOptions) -> None:
    """One round's values take every lane through the steps of the iteration, in their
    order, to its next request or its end."""
    phase = st.phase[lanes]
    took_p, kept_p = receive_projection(st, lanes[phase == PROJECTION])
    searching = receive_trials(st, lanes[phase == TRIAL], opt)
    took_q, kept_q = receive_projection(st, lanes[phase == LS_PROJECTION])
    ended = continue_line_search(st, np.concatenate([searching, kept_q]), opt)
    moved = end_line_search(st, ended, opt)
    ahead = next_gradient(st, np.concatenate([took_p, took_q, moved]), opt)
    grads = lanes[phase == GRADIENT]
    centred = grads[st.n_head[grads] == 1]
    st.gu[centred], st.gu_known[centred] = st.head_vals[centred, 0], True
    idx = np.concatenate([grads, ahead])
    h = np.concatenate([st.h[grads], st.ahead_h[ahead]])
    vals = np.concatenate([st.stencil_vals[grads], st.ahead_vals[ahead]])
    iterating = stopping_test(st, gradient_step(st, idx, h, vals, opt), opt)
    hlrf_step(st, np.concatenate([projection_first(st, iterating, opt), kept_p]), opt)
