"""The slew manoeuvre, its feed-forward torque and its prescribed hub motion (decision D7).

A torque profile is a list of :class:`Segment` on which the torque per unit scale is
``p0 + p1 s + amp sin(freq s + phase)``, ``s = t - t0``. For the cycloidal and bang-bang
profiles the unit is the rigid-body angular acceleration [rad/s^2] and the scale is the
nominal rigid inertia ``J = I_m1 + rho A L^3 / 3 + m_p L^2`` [kg m^2]; for a sampled
torque the unit is N m and the scale is 1. After the slew the torque is zero.

With ``manoeuvre.drive = "prescribed"`` the same segments are the hub's acceleration
itself: :func:`reference_motion` integrates them into the slew's angle and rate, which
the hub follows exactly, and the torque is computed from the motion (Eq. 9).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .parameters import Manoeuvre


@dataclass(frozen=True)
class Segment:
    t0: float  #: start [s]
    t1: float  #: end [s] (inf for the last segment)
    p0: float = 0.0
    p1: float = 0.0
    amp: float = 0.0
    freq: float = 0.0  #: [rad/s]
    phase: float = 0.0  #: [rad]

    def value(self, t: np.ndarray) -> np.ndarray:
        s = t - self.t0
        out = self.p0 + self.p1 * s
        if self.amp:
            out = out + self.amp * np.sin(self.freq * s + self.phase)
        return out

    def integrals(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The first and second integrals of :meth:`value` from ``t0`` to ``t``: for an
        acceleration [rad/s^2], the rate [rad/s] and angle [rad] gained since ``t0``."""
        s = t - self.t0
        first = self.p0 * s + self.p1 * s**2 / 2
        second = self.p0 * s**2 / 2 + self.p1 * s**3 / 6
        if self.amp:
            W, th = self.freq, self.phase
            first = first + self.amp * (np.cos(th) - np.cos(W * s + th)) / W
            second = second + self.amp * (s * np.cos(th) / W - (np.sin(W * s + th) - np.sin(th)) / W**2)
        return first, second


def segments(man: Manoeuvre) -> list[Segment]:
    """The torque profile per unit scale as segments covering ``[0, inf)``."""
    T = man.duration
    if man.profile == "cycloidal":
        w = 2 * np.pi / T
        segs = [Segment(0.0, T, amp=man.angle * w / T, freq=w)]
    elif man.profile == "bang-bang":
        a0 = 4 * man.angle / T**2
        segs = [Segment(0.0, T / 2, p0=a0), Segment(T / 2, T, p0=-a0)]
    else:
        t = np.asarray(man.torque_times, float)
        tau = np.asarray(man.torque_samples, float)
        slope = np.diff(tau) / np.diff(t)
        segs = [Segment(float(a), float(b), p0=float(v), p1=float(k)) for a, b, v, k in zip(t[:-1], t[1:], tau[:-1], slope)]
    segs.append(Segment(T, np.inf))
    return segs


def uses_inertia_scale(man: Manoeuvre) -> bool:
    """True when the torque is the rigid acceleration times the nominal inertia."""
    return man.profile != "sampled"


def rigid_inertia(hub_inertia, rho_a, tip_mass, length):
    """Nominal rigid-body inertia about the hub, ``J = I_m1 + rho A L^3/3 + m_p L^2`` [kg m^2]."""
    return np.asarray(hub_inertia) + np.asarray(rho_a) * length**3 / 3 + np.asarray(tip_mass) * length**2


def torque(man: Manoeuvre, t: np.ndarray, scale: np.ndarray | float = 1.0) -> np.ndarray:
    """Torque tau(t) [N m] for each scale (S,) at times t (nt,): shape (S, nt)."""
    t = np.asarray(t, dtype=float)
    unit = np.zeros_like(t)
    for seg in segments(man):
        sel = (t >= seg.t0) & (t < seg.t1)
        unit[sel] = seg.value(t[sel])
    return np.atleast_1d(np.asarray(scale, float))[:, None] * unit[None, :]


def reference_motion(man: Manoeuvre, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The slew from rest, angle phi [rad], rate phi' [rad/s] and acceleration phi''
    [rad/s^2] at times t (nt,) [s]: the segments integrated exactly (the hub motion of
    ``drive = "prescribed"``; cycloidal and bang-bang profiles only)."""
    if not uses_inertia_scale(man):
        raise ValueError("a sampled torque prescribes no hub motion (reference_motion needs cycloidal or bang-bang)")
    t = np.asarray(t, dtype=float)
    angle, rate, accel = np.zeros_like(t), np.zeros_like(t), np.zeros_like(t)
    angle0 = rate0 = 0.0
    for seg in segments(man):
        sel = (t >= seg.t0) & (t < seg.t1)
        first, second = seg.integrals(t[sel])
        accel[sel] = seg.value(t[sel])
        rate[sel] = rate0 + first
        angle[sel] = angle0 + rate0 * (t[sel] - seg.t0) + second
        if np.isfinite(seg.t1):
            first, second = seg.integrals(np.array(seg.t1))
            angle0, rate0 = angle0 + rate0 * (seg.t1 - seg.t0) + float(second), rate0 + float(first)
    return angle, rate, accel


def window(man: Manoeuvre) -> tuple[float, float]:
    """Time window [s] over which the vibration measure delta is taken (D8)."""
    end = man.duration + man.rest_time
    return (0.0, end) if man.window == "motion" else (man.duration, end)
