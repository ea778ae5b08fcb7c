"""The slew manoeuvre and its feed-forward torque (decision D7).

A torque profile is a list of :class:`Segment` on which the torque per unit scale is
``p0 + p1 s + amp sin(freq s + phase)``, ``s = t - t0``. For the cycloidal and bang-bang
profiles the unit is the rigid-body angular acceleration [rad/s^2] and the scale is the
nominal rigid inertia ``J = I_m1 + rho A L^3 / 3 + m_p L^2`` [kg m^2]; for a sampled
torque the unit is N m and the scale is 1. After the slew the torque is zero.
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


def window(man: Manoeuvre) -> tuple[float, float]:
    """Time window [s] over which the vibration measure delta is taken (D8)."""
    end = man.duration + man.rest_time
    return (0.0, end) if man.window == "motion" else (man.duration, end)
