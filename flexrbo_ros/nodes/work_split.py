"""Splitting a batch of designs among reliability servers, and the retry bookkeeping.

The optimiser node evaluates each generation by sending contiguous chunks of the
population to the EvaluateDesigns servers it has discovered and gathering the answers.
:class:`Gather` decides, as pure bookkeeping (no rclpy, no threads, no clock of its own:
every method takes ``now``), which chunk goes to which server and what to do when a call
fails, times out or its server vanishes:

- at the start the batch is cut into one balanced chunk per server;
- a chunk whose call failed (transport error, timeout, server gone) is sent again to
  the live server with the least outstanding work, preferring servers that have not
  failed that chunk before; after ``max_attempts`` failed attempts the batch fails;
- a call outstanding much longer than the others took (``slack`` times the median time
  per design of the answers so far, plus ``min_wait`` seconds) gets a *backup* call on an
  idle server; whichever answer comes first is kept and later duplicates are ignored.
  This recovers from a server killed without a goodbye (its DDS participant lingers
  until its lease expires) long before any hard timeout;
- a hard ``call_timeout`` counts an attempt as failed.

Answers are deterministic functions of the designs (common random numbers in the
library), so a chunk answered twice, or by another server, gives the same values: a
lost server loses nothing.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass, field
from statistics import median
from typing import Any, Iterable, Sequence


def balanced_chunks(n: int, parts: int) -> list[tuple[int, int]]:
    """``parts`` contiguous ``[lo, hi)`` ranges covering ``range(n)``, sizes differing by
    at most one (larger first); fewer ranges when ``n < parts``; none when ``n == 0``."""
    if n < 0 or parts < 1:
        raise ValueError(f"need n >= 0 and parts >= 1, got n={n}, parts={parts}")
    parts = min(parts, n)
    out = []
    lo = 0
    for p in range(parts):
        size = n // parts + (1 if p < n % parts else 0)
        out.append((lo, lo + size))
        lo += size
    return out


@dataclass(frozen=True)
class Assignment:
    """Send designs ``[lo, hi)`` to ``server``; report back with ``token``."""

    token: int
    chunk: int
    server: str
    lo: int
    hi: int
    backup: bool = False

    @property
    def size(self) -> int:
        return self.hi - self.lo


@dataclass
class _Attempt:
    assignment: Assignment
    started: float
    finished: float | None = None
    outcome: str = "pending"  # pending | done | failed | superseded


@dataclass
class _Chunk:
    index: int
    lo: int
    hi: int
    attempts: list[_Attempt] = field(default_factory=list)
    result: Any = None
    done: bool = False
    failures: int = 0

    @property
    def outstanding(self) -> list[_Attempt]:
        return [a for a in self.attempts if a.outcome == "pending"]

    @property
    def size(self) -> int:
        return self.hi - self.lo


class BatchFailed(RuntimeError):
    """The batch cannot be completed (every attempt of a chunk failed, or a refusal)."""


class Gather:
    """Bookkeeping of one batch of ``n_items`` designs over ``servers`` (see module doc)."""

    def __init__(self, n_items: int, servers: Sequence[str], *, now: float, n_chunks: int | None = None,
                 max_attempts: int = 4, call_timeout: float = 300.0, slack: float = 3.0, min_wait: float = 2.0,
                 prior_time_per_item: float | None = None):
        if n_items < 1:
            raise ValueError("a batch needs at least one item")
        if max_attempts < 1 or not (call_timeout > 0) or not (slack >= 1) or not (min_wait >= 0):
            raise ValueError("max_attempts >= 1, call_timeout > 0, slack >= 1 and min_wait >= 0 are required")
        self.n_items = n_items
        self.max_attempts = max_attempts
        self.call_timeout = call_timeout
        self.slack = slack
        self.min_wait = min_wait
        self.alive: list[str] = []
        self.lost: set[str] = set()
        self._tokens = itertools.count(1)
        self._attempts: dict[int, _Attempt] = {}
        self.error: str | None = None
        self.events: list[str] = []  #: human-readable log of retries and backups
        self.prior_time_per_item = prior_time_per_item
        for s in servers:
            self.add_server(s)
        parts = n_chunks if n_chunks else max(1, len(self.alive))
        self.chunks = [_Chunk(i, lo, hi) for i, (lo, hi) in enumerate(balanced_chunks(n_items, parts))]
        self._started = now

    # -- servers -----------------------------------------------------------------------
    def add_server(self, server: str) -> None:
        """A server (re)discovered; a lost one comes back only if rediscovered."""
        if server not in self.alive:
            self.alive.append(server)
        self.lost.discard(server)

    def server_lost(self, server: str, now: float) -> list[Assignment]:
        """``server`` is gone: fail its outstanding attempts and reassign their chunks."""
        if server in self.alive:
            self.alive.remove(server)
        self.lost.add(server)
        out: list[Assignment] = []
        for att in list(self._attempts.values()):
            if att.outcome == "pending" and att.assignment.server == server:
                out += self.on_failure(att.assignment.token, f"server {server} vanished", now)
        return out

    def load(self, server: str) -> int:
        """Designs outstanding on ``server``."""
        return sum(a.assignment.size for a in self._attempts.values()
                   if a.outcome == "pending" and a.assignment.server == server)

    # -- assignments ---------------------------------------------------------------------
    def _assign(self, chunk: _Chunk, server: str, now: float, backup: bool = False) -> Assignment:
        a = Assignment(next(self._tokens), chunk.index, server, chunk.lo, chunk.hi, backup)
        att = _Attempt(a, now)
        chunk.attempts.append(att)
        self._attempts[a.token] = att
        return a

    def _pick(self, chunk: _Chunk, *, idle_only: bool = False) -> str | None:
        busy = {a.assignment.server for a in chunk.outstanding}
        tried_bad = {a.assignment.server for a in chunk.attempts if a.outcome == "failed"}
        cands = [s for s in self.alive if s not in busy]
        if idle_only:
            cands = [s for s in cands if self.load(s) == 0]
        if not cands:
            return None
        fresh = [s for s in cands if s not in tried_bad]
        pool = fresh or cands
        return min(pool, key=lambda s: (self.load(s), self.alive.index(s)))

    def start(self, now: float, avoid: Iterable[str] = ()) -> list[Assignment]:
        """The first assignments: chunk i to server i (round robin), leaving out the
        servers in ``avoid`` (slow in an earlier batch) while others are available."""
        avoid = set(avoid)
        pool = [s for s in self.alive if s not in avoid] or list(self.alive)
        out = []
        for i, chunk in enumerate(self.chunks):
            if not pool:
                break
            out.append(self._assign(chunk, pool[i % len(pool)], now))
        return out

    def on_result(self, token: int, result: Any, now: float) -> bool:
        """An answer arrived; False if it was a duplicate (the chunk was already done)."""
        att = self._attempts.get(token)
        if att is None:
            return False
        chunk = self.chunks[att.assignment.chunk]
        att.finished = now
        if chunk.done:
            att.outcome = "superseded"
            return False
        att.outcome = "done"
        chunk.done = True
        chunk.result = result
        for other in chunk.outstanding:  # the backups (or the original) are not needed
            other.outcome = "superseded"
        return True

    def on_failure(self, token: int, reason: str, now: float) -> list[Assignment]:
        """A call failed (not a refusal): retry its chunk elsewhere if it is still open."""
        att = self._attempts.get(token)
        if att is None or att.outcome != "pending":
            return []
        att.outcome = "failed"
        att.finished = now
        chunk = self.chunks[att.assignment.chunk]
        if chunk.done:
            return []
        chunk.failures += 1
        self.events.append(f"designs {chunk.lo}..{chunk.hi - 1} on {att.assignment.server} failed: {reason}")
        if chunk.failures >= self.max_attempts:
            self.error = (f"designs {chunk.lo}..{chunk.hi - 1} failed {chunk.failures} times "
                          f"(last: {reason})")
            return []
        if chunk.outstanding:  # a backup is already running
            return []
        server = self._pick(chunk)
        if server is None:
            return []  # waits for a server: see :meth:`poll`
        self.events.append(f"designs {chunk.lo}..{chunk.hi - 1} retried on {server}")
        return [self._assign(chunk, server, now)]

    def refuse(self, reason: str) -> None:
        """A server refused a chunk (``success: false``): every server would, so stop."""
        self.error = reason

    def time_per_item(self) -> float | None:
        """Median wall time per design of this batch's answers (else the prior), [s]."""
        rates = [(a.finished - a.started) / a.assignment.size for a in self._attempts.values()
                 if a.outcome == "done" and a.finished is not None]
        return median(rates) if rates else self.prior_time_per_item

    def slow_servers(self) -> set[str]:
        """Servers whose attempt was overtaken by a backup and never answered: the node
        avoids them in later batches until they answer something again."""
        out = set()
        for c in self.chunks:
            if c.done and any(a.assignment.backup and a.outcome == "done" for a in c.attempts):
                out |= {a.assignment.server for a in c.attempts if a.outcome == "superseded" and a.finished is None}
        return out

    def poll(self, now: float) -> list[Assignment]:
        """Timeouts, backups for stragglers, and chunks waiting for a server."""
        out: list[Assignment] = []
        for att in list(self._attempts.values()):
            if att.outcome == "pending" and now - att.started > self.call_timeout:
                out += self.on_failure(att.assignment.token, f"no answer within {self.call_timeout:g} s", now)
        rate = self.time_per_item()
        for chunk in self.chunks:
            if chunk.done or self.error:
                continue
            pending = chunk.outstanding
            if not pending:  # failed and not yet reassigned (no server was free)
                server = self._pick(chunk)
                if server is not None:
                    self.events.append(f"designs {chunk.lo}..{chunk.hi - 1} retried on {server}")
                    out.append(self._assign(chunk, server, now))
                continue
            if rate is None or len(pending) > 1:
                continue
            oldest = min(a.started for a in pending)
            if now - oldest > self.slack * rate * chunk.size + self.min_wait:
                server = self._pick(chunk, idle_only=True)
                if server is not None:
                    self.events.append(f"designs {chunk.lo}..{chunk.hi - 1} slow on "
                                       f"{pending[0].assignment.server}: backup on {server}")
                    out.append(self._assign(chunk, server, now, backup=True))
        return out

    # -- state ---------------------------------------------------------------------------
    @property
    def complete(self) -> bool:
        return all(c.done for c in self.chunks)

    @property
    def failed(self) -> bool:
        return self.error is not None

    @property
    def waiting_for_server(self) -> bool:
        """Open chunks with nothing outstanding and no live server to send them to."""
        return (not self.failed) and any(not c.done and not c.outstanding for c in self.chunks) and not self.alive

    def outstanding(self) -> list[Assignment]:
        return [a.assignment for a in self._attempts.values() if a.outcome == "pending"]

    def results(self) -> list[Any]:
        """The chunk results in design order (raises :class:`BatchFailed` if not complete)."""
        if self.error:
            raise BatchFailed(self.error)
        if not self.complete:
            raise BatchFailed("batch not complete")
        return [c.result for c in self.chunks]

    def answered_by(self) -> dict[str, int]:
        """Designs answered per server (the kept answers)."""
        out: dict[str, int] = {}
        for c in self.chunks:
            for a in c.attempts:
                if a.outcome == "done":
                    out[a.assignment.server] = out.get(a.assignment.server, 0) + a.assignment.size
        return out
