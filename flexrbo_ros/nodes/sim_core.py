"""The simulator's logic without ROS: runs of the manoeuvre stepped in real time.

A *run* is one manoeuvre (D7) from rest: the link starts undeformed and at rest, the hub
at the angle where the previous run left it (the dynamics do not depend on the hub angle
itself, so the offset is added on output and the integrated state is exactly that of
:func:`flexrbo_ros.model.nonlinear_response.integrate`). A run lasts ``T + t_r`` (the D8
window); the time step is the integrator's, rounded so that a whole number of steps
fills the run, exactly as :func:`integrate` does. With ``repeat`` a new run follows at
once; without it the link vibrates freely (zero feed-forward torque) until the next
:meth:`SimulatorCore.start_run`.

The hub angle is continuous: it is never wrapped, within a run or across runs (a
continuous joint). A new run starts one step after the last sample of the old state was
given out, so no two samples share an instant.

The torque applied at a step is the feed-forward torque of the run at the step's
mid-point (computed for the whole run at its start, like :func:`integrate`) plus the
last external torque command, if that command is younger than ``torque_timeout``
seconds of simulation time; after the timeout the command falls back to zero. Commands
are clipped to ``max_torque_command``; should the state still diverge (non-finite; a
command of 10 N m held for about a second spins the hub fast enough), the simulator
starts a new run from rest at the hub angle reached, drops that command (later ones
apply) and says so in :attr:`SimulatorCore.events`. A divergence counts as the design's
own when the run without commands diverges too (integrated to the run's end once);
only those count: when :data:`MAX_DIVERGED_RUNS` runs in a row diverge by
themselves (a design that cannot be simulated at this step), the simulator holds the
link at rest, starting no more runs and ignoring commands (:attr:`SimulatorCore.halted`,
said once in the events), until a setting of the simulation changes (design, random
parameters, seed, uncertainty, model parameters), :meth:`SimulatorCore.reset` or
:meth:`SimulatorCore.start_manoeuvre`. Commands that drive a stable design to divergence
never lock it: each such run restarts and the commands keep working.

With ``random_parameters`` each run draws the uncertain inputs ``u`` (D9/D10) from
``numpy.random.default_rng([seed, run])``: reproducible per run, independent across runs.

Without random inputs and without torque commands every run is the same (same design,
same start from rest, same torque), so with ``reuse_runs`` (default) the states of the
first such run are kept and later runs replay them instead of integrating again: the
same bits at a fraction of the CPU.
A torque command during a replay switches the rest of that run back to integration.

No rclpy here: :mod:`.simulator_node` calls :meth:`SimulatorCore.advance` from a timer and
publishes the :class:`Sample` objects it returns.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

import numpy as np

from flexrbo_ros.model import manoeuvre as mv
from flexrbo_ros.model.dynamics import build_system
from flexrbo_ros.model.fem import hermite
from flexrbo_ros.model.nonlinear_response import DEFAULT_DT, MidpointIntegrator
from flexrbo_ros.model.parameters import Design, ManipulatorParameters, ParameterError
from flexrbo_ros.model.uncertainty import UncertaintyModel

#: largest number of integration steps one call of :meth:`SimulatorCore.advance` takes
MAX_STEPS_PER_CALL = 20000
#: most integration steps of one run (its feed-forward torque is precomputed: 8 bytes each)
MAX_RUN_STEPS = 10_000_000


def run_grid(params: ManipulatorParameters, dt: float) -> tuple[int, float, np.ndarray]:
    """Steps ``n``, step ``dt`` [s] and the node times (n+1,) [s] of one run: the same
    grid :func:`flexrbo_ros.model.nonlinear_response.integrate` uses."""
    if not (math.isfinite(dt) and dt > 0):
        raise ParameterError(f"time step must be a positive number of seconds, got {dt!r}")
    t_end = mv.window(params.manoeuvre)[1]
    n = int(np.ceil(t_end / dt - 1e-9))
    if n > MAX_RUN_STEPS:
        raise ParameterError(f"a run of {t_end:g} s in steps of {dt:g} s is {n} steps; at most {MAX_RUN_STEPS} "
                             f"(a shorter manoeuvre or a longer dt)")
    return n, t_end / n, np.linspace(0.0, t_end, n + 1)


def run_draw(seed: int, run: int, dim: int) -> np.ndarray:
    """Standard-normal inputs (dim,) of run ``run`` for seed ``seed`` (both >= 0)."""
    return np.random.default_rng([int(seed), int(run)]).standard_normal(dim)


def link_points(q: np.ndarray, length: float, n_elements: int, hub_angle: float,
                per_element: int = 8, deflection_scale: float = 1.0) -> np.ndarray:
    """Points (M, 2) [m] of the deflected link in the base frame.

    The transverse deflection ``w(x)`` is the cubic Hermite interpolant of the nodal
    deflections and slopes in ``q = [phi, u_1, theta_1, ...]`` (node 0 clamped);
    ``deflection_scale`` magnifies it for display (1 = true geometry).
    """
    q = np.asarray(q, float).ravel()
    nodal = np.concatenate([[0.0, 0.0], q[1:]]).reshape(n_elements + 1, 2)
    l = length / n_elements
    xi = np.linspace(0.0, 1.0, per_element + 1)[:-1]
    N, _ = hermite(xi, l)  # (P, 4)
    xs, ws = [], []
    for e in range(n_elements):
        dofs = np.concatenate([nodal[e], nodal[e + 1]])
        xs.append((e + xi) * l)
        ws.append(N @ dofs)
    xs.append([length])
    ws.append([nodal[-1, 0]])
    x = np.concatenate(xs)
    w = np.concatenate(ws) * deflection_scale
    c, s = math.cos(hub_angle), math.sin(hub_angle)
    return np.column_stack([x * c - w * s, x * s + w * c])


#: runs in a row that diverge before the simulator holds the link at rest
MAX_DIVERGED_RUNS = 3
#: the settings whose change ends a hold at rest (they change what is simulated)
_SIMULATION_SETTINGS = ("design", "random_parameters", "seed", "uncertainty", "params", "dt")


@dataclass(frozen=True)
class RunInfo:
    """What a run is: its index, the inputs drawn and their physical values."""

    index: int
    u: np.ndarray | None  #: standard-normal inputs (dim,), None = mean inputs
    names: list[str]
    physical: list[float]
    steps: int
    dt: float  #: [s]
    duration: float  #: [s] T + t_r
    design: Design | None = None  #: the design of this run

    def describe(self) -> str:
        if self.u is None:
            inputs = "mean inputs"
        else:
            inputs = ", ".join(f"{n}={v:.6g}" for n, v in zip(self.names, self.physical))
        return f"run {self.index}: {self.duration:g} s in {self.steps} steps of {self.dt:.6g} s, {inputs}"


@dataclass(frozen=True)
class Sample:
    """The published state after a step (SI units, REP 103)."""

    run: int
    time_from_start: float  #: [s] since the start of the run
    sim_time: float  #: [s] simulation time since the simulator started
    hub_angle: float  #: [rad]
    hub_rate: float  #: [rad/s]
    torque: float  #: [N m] applied at the last step (mid-step value)
    tip_deflection: float  #: [m] in the rotating frame
    tip_rate: float  #: [m/s]
    tip_position: tuple[float, float]  #: [m] in the base frame
    q: np.ndarray = field(repr=False)  #: state (d,), hub angle offset included


@dataclass
class SimulatorSettings:
    """The simulator's parameters (the node's ROS parameters map onto these)."""

    params: ManipulatorParameters = field(default_factory=ManipulatorParameters)
    design: Design = field(default_factory=lambda: Design(2e-5, 0.002, 0.028))
    dt: float = DEFAULT_DT  #: [s] integration step (rounded per run, see :func:`run_grid`)
    publish_every: int = 20  #: publish a sample every this many steps
    repeat: bool = True
    random_parameters: bool = False
    seed: int = 0
    uncertainty: str = "lumped"
    torque_timeout: float = 0.5  #: [s] of simulation time
    #: [N m] largest torque command magnitude (larger ones are clipped); the default
    #: manoeuvre's feed-forward peak is about 1 N m; 100 N m diverges within 0.1 s, 10 N m
    #: held for about a second (see the divergence guard)
    max_torque_command: float = 10.0
    reuse_runs: bool = True  #: replay the states of an identical earlier run (see the module docstring)

    def validate(self) -> None:
        run_grid(self.params, self.dt)
        UncertaintyModel(self.params, self.uncertainty)
        if not isinstance(self.publish_every, (int, np.integer)) or self.publish_every < 1:
            raise ParameterError(f"publish_every must be an integer >= 1, got {self.publish_every!r}")
        if not isinstance(self.seed, (int, np.integer)) or self.seed < 0:
            raise ParameterError(f"seed must be an integer >= 0, got {self.seed!r}")
        if not (math.isfinite(self.torque_timeout) and self.torque_timeout >= 0):
            raise ParameterError(f"torque_timeout must be >= 0 s, got {self.torque_timeout!r}")
        if not (math.isfinite(self.max_torque_command) and self.max_torque_command > 0):
            raise ParameterError(f"max_torque_command must be > 0 N m, got {self.max_torque_command!r}")


class SimulatorCore:
    """Steps runs of the manoeuvre; see the module docstring."""

    def __init__(self, settings: SimulatorSettings | None = None):
        self.settings = settings or SimulatorSettings()
        self.settings.validate()
        self.sim_time = 0.0
        self.run_count = 0
        self.run: RunInfo | None = None
        self._offset = 0.0
        self._command: tuple[float, float] | None = None  # (torque, sim time received)
        self._first_pending = True
        self._emitted_at: float | None = None  # sim_time of the last sample given out
        self.events: list[str] = []  #: what the node should log (divergence restarts), drained by it
        self.halted = False  #: holding at rest after MAX_DIVERGED_RUNS divergent runs in a row
        self._diverged = 0  # runs in a row that diverged
        self._kept: tuple[tuple, np.ndarray, np.ndarray] | None = None  # (key, q (n+1, 1, d), v)
        self._replay: tuple[np.ndarray, np.ndarray] | None = None
        self._free: tuple | None = None  # (run key, q, v, steps): the run without commands, checked so far
        self._record: tuple[list, list] | None = None
        self.start_run()

    # -- configuration --------------------------------------------------------------
    def update(self, **changes) -> None:
        """Change settings; they apply from the next run (validated first), at once when
        the link is held at rest after repeated divergence."""
        new = replace(self.settings, **changes)
        new.validate()
        old, self.settings = self.settings, new
        if any(getattr(old, k) != getattr(new, k) for k in _SIMULATION_SETTINGS):
            held = self.halted
            self._resume()
            if held:
                self.start_run()

    def _resume(self) -> None:
        """Leave the hold at rest (new settings, a reset or a new manoeuvre)."""
        self.halted = False
        self._diverged = 0

    # -- runs -------------------------------------------------------------------------
    def start_run(self, angle: float | None = None) -> RunInfo:
        """Start a new run from rest at the current hub angle (or at ``angle`` [rad])."""
        s = self.settings
        if angle is not None:
            self._offset = float(angle)
        elif self.run is not None:  # continue from the hub angle reached (continuous: never wrapped)
            self._offset = self.hub_angle
        model = UncertaintyModel(s.params, s.uncertainty)
        u = run_draw(s.seed, self.run_count, model.dim) if s.random_parameters else None
        if u is None:
            names, physical = [], []
        else:
            names, values = model.physical(u[None])
            physical = [float(v) for v in values[0]]
        design = s.design.to_array()[None]
        self.system = build_system(design, s.params, None if u is None else u[None], s.uncertainty)
        n, dt, t = run_grid(s.params, s.dt)
        self.integrator = MidpointIntegrator(self.system, dt)
        # the feed-forward torque at the step mid-points, exactly as integrate() builds it
        self._tau_mid = mv.torque(s.params.manoeuvre, t[:-1] + 0.5 * dt, self.system.torque_scale)[0]
        self._t = t
        self.q, self.v = self.integrator.zeros()
        self.step_index = 0
        self._last_tau = 0.0
        # an identical earlier run (mean inputs, same design, parameters and grid): replay it
        key = (tuple(design[0]), id(s.params), s.uncertainty, n, dt) if (u is None and s.reuse_runs) else None
        self._run_key = key
        if key is None or self._free is None or self._free[0] != key:  # a run of its own: check it anew
            self._free = (key, self.q, self.v, 0)
        self._replay = self._record = None
        if key is not None and self._kept is not None and self._kept[0] == key:
            self._replay = (self._kept[1], self._kept[2])
        elif key is not None:
            self._record = ([self.q], [self.v])
        if self._emitted_at is not None and self._emitted_at >= self.sim_time:
            # a sample of the old state was given at this instant: the new run's first
            # sample (at rest) comes one step later, so stamps never repeat
            self.sim_time = self._emitted_at + dt
        self.run = RunInfo(self.run_count, u, names, physical, n, dt, float(t[-1]), s.design)
        self.run_count += 1
        self._first_pending = True
        return self.run

    def reset(self) -> RunInfo:
        """Back to rest at hub angle 0, run counter to 0, and a new run (run 0)."""
        self.run = None
        self._offset = 0.0
        self.run_count = 0
        self._command = None
        self._resume()
        return self.start_run()

    def start_manoeuvre(self) -> RunInfo:
        """A new run now (from rest at the current hub angle), also out of a hold at rest."""
        self._resume()
        return self.start_run()

    # -- torque command ---------------------------------------------------------------
    def command(self, torque: float) -> float:
        """An external hub torque [N m] added to the feed-forward torque until it times out;
        clipped to +-``max_torque_command``. Returns the torque applied."""
        if not math.isfinite(torque):
            raise ParameterError(f"torque command must be finite, got {torque!r}")
        limit = self.settings.max_torque_command
        applied = min(max(float(torque), -limit), limit)
        self._command = (applied, self.sim_time)
        return applied

    def command_torque(self) -> float | None:
        if self._command is None:
            return None
        tau, t0 = self._command
        if self.sim_time - t0 > self.settings.torque_timeout:
            self._command = None
            return None
        return tau

    # -- state ------------------------------------------------------------------------
    @property
    def time_from_start(self) -> float:
        """[s] since the start of the run, on the run's grid (k * dt)."""
        run = self.run
        if self.step_index <= run.steps:
            return float(self._t[self.step_index])
        return self.step_index * run.dt

    @property
    def hub_angle(self) -> float:
        return self._offset + float(self.q[0, 0])

    def sample(self) -> Sample:
        ti = self.system.matrices.mesh.tip_index
        L = self.settings.params.link.length
        phi = self.hub_angle
        u = float(self.q[0, ti])
        c, s = math.cos(phi), math.sin(phi)
        q = self.q[0].copy()
        q[0] = phi
        self._emitted_at = self.sim_time
        return Sample(
            run=self.run.index, time_from_start=self.time_from_start, sim_time=self.sim_time,
            hub_angle=phi, hub_rate=float(self.v[0, 0]), torque=self._last_tau,
            tip_deflection=u, tip_rate=float(self.v[0, ti]),
            tip_position=(L * c - u * s, L * s + u * c), q=q,
        )

    # -- stepping ---------------------------------------------------------------------
    def step(self) -> None:
        """One integration step (and the start of the next run when this one ends)."""
        run = self.run
        k = self.step_index
        if self.halted:  # at rest, no torque: nothing to integrate
            self._command = None
            self._last_tau = 0.0
            self.step_index = k + 1
            self.sim_time += run.dt
            return
        tau = float(self._tau_mid[k]) if k < run.steps else 0.0
        cmd = self.command_torque()
        if cmd is not None:
            tau = tau + cmd
            self._replay = self._record = None  # this run is no longer the standard one
        if self._replay is not None and k < run.steps:
            self.q, self.v = self._replay[0][k + 1], self._replay[1][k + 1]
        else:
            q_before = self.q
            with np.errstate(all="ignore"):  # a diverging state is caught below, not warned about
                self.q, self.v = self.integrator.step(self.q, self.v, np.array([tau]))
            if not (np.all(np.isfinite(self.q)) and np.all(np.isfinite(self.v))):
                self.q = q_before
                self._on_divergence(k, tau, cmd)
                return
            if k + 1 == run.steps:  # a whole run without divergence
                self._diverged = 0
            if self._record is not None and k < run.steps:
                self._record[0].append(self.q)
                self._record[1].append(self.v)
                if k + 1 == run.steps:  # a whole standard run: keep it
                    qs, vs = np.stack(self._record[0]), np.stack(self._record[1])
                    qs.setflags(write=False)
                    vs.setflags(write=False)
                    self._kept = (self._run_key, qs, vs)
                    self._record = None
        self._last_tau = tau
        self.step_index = k + 1
        self.sim_time += run.dt

    def _on_divergence(self, k: int, tau: float, cmd: float | None) -> None:
        """The state diverged at step ``k``: a new run from rest at the orientation the hub
        had reached (the angle wrapped to (-pi, pi]: the same pose, and an angle the
        diverging steps had driven to 1e198 rad would spoil every later run); the command
        that drove it there is dropped, later ones apply. Only a divergence the design
        makes by itself (the run without commands diverges too) counts towards the hold."""
        run = self.run
        angle = math.remainder(self.hub_angle, 2.0 * math.pi) if math.isfinite(self.hub_angle) else 0.0
        self._command = None
        by_command = cmd is not None and self._stable_without_commands()
        self.events.append(f"the state diverged at {self.time_from_start:.4f} s of run {run.index} "
                           f"(hub torque {tau:.4g} N m{', the commanded torque drove it' if by_command else ''}): "
                           f"a new run from rest at hub angle {angle:.6g} rad; the torque command is dropped"
                           + ("; later commands apply" if by_command else ""))
        if not by_command:
            self._diverged += 1
            if self._diverged >= MAX_DIVERGED_RUNS:
                self.halted = True
                self.events.append(
                    f"the state diverged in {self._diverged} runs in a row without torque commands driving it: design "
                    f"{self.settings.design.to_array().tolist()} is not simulated stably at dt = {run.dt:g} s; "
                    f"holding the link at rest, torque commands ignored (change design.*, or call "
                    f"~/start_manoeuvre or ~/reset)")
        self.start_run(angle)

    def _stable_without_commands(self) -> bool:
        """True when this run, integrated from rest under its feed-forward torque alone,
        stays finite to its end (at most :data:`MAX_STEPS_PER_CALL` steps: what one
        :meth:`advance` integrates). A design that diverges by itself under no command
        often diverges far sooner under one (h = 10 um: 2 ms under 0.5 N m, 19 ms
        without), so the whole run is the test, not the step reached. Integrated from the
        step this run was last checked to; for mean inputs once per design."""
        steps = min(self.run.steps, MAX_STEPS_PER_CALL)
        if self._kept is not None and self._run_key is not None and self._kept[0] == self._run_key:
            return True  # this standard run (mean inputs) finished without diverging
        key, q, v, done = self._free
        with np.errstate(all="ignore"):
            for j in range(done, steps):
                q, v = self.integrator.step(q, v, self._tau_mid[j:j + 1])
                if not (np.all(np.isfinite(q)) and np.all(np.isfinite(v))):
                    return False
        self._free = (key, q, v, max(done, steps))
        return True

    def advance(self, duration: float) -> list[Sample]:
        """Integrate ``duration`` seconds of simulation time (whole steps, at most
        :data:`MAX_STEPS_PER_CALL`); return the samples due on the way (one every
        ``publish_every`` steps of a run, the first at the run's start)."""
        out: list[Sample] = []
        if self._first_pending:  # a run's first sample: the state at rest
            out.append(self.sample())
            self._first_pending = False
        target = self.sim_time + max(0.0, duration)
        steps = 0
        while self.sim_time + 0.5 * self.run.dt <= target and steps < MAX_STEPS_PER_CALL:
            self.step()
            steps += 1
            if self._first_pending:  # the step restarted the run (the state diverged)
                out.append(self.sample())
                self._first_pending = False
                continue
            if self.step_index % self.settings.publish_every == 0 or self.step_index == self.run.steps:
                out.append(self.sample())
            if self.step_index >= self.run.steps and self.settings.repeat and not self.halted:
                self.start_run()
                out.append(self.sample())
                self._first_pending = False
        return out
