"""The node suite's logic that is not ROS plumbing, tested without rclpy:
real-time stepping of the simulator, request validation and message fields, splitting a
population among servers and the retry bookkeeping."""

from __future__ import annotations

import math

import numpy as np
import pytest

from flexrbo_ros.model.dynamics import build_system
from flexrbo_ros.model.nonlinear_response import integrate
from flexrbo_ros.model.parameters import Design, ManipulatorParameters
from flexrbo_ros.model.uncertainty import UncertaintyModel
from flexrbo_ros import service as cv
from flexrbo_ros.nodes.sim_core import (MAX_DIVERGED_RUNS, SimulatorCore, SimulatorSettings, link_points, run_draw,
                                        run_grid)
from flexrbo_ros.nodes.optimiser_node import OptimiserNode
from flexrbo_ros.nodes.work_split import Gather, balanced_chunks

SHORT = ManipulatorParameters().override({"manoeuvre.duration": 0.2, "manoeuvre.rest_time": 0.1})
DESIGN = [2e-5, 0.002, 0.028]


# ----------------------------------------------------------------------------- simulator
def _index(sample, dt):
    return int(round(sample.time_from_start / dt))


def test_simulator_runs_equal_the_in_process_integration():
    s = SimulatorSettings(params=SHORT, design=Design(*DESIGN), dt=1e-3, publish_every=7)
    core = SimulatorCore(s)
    samples = core.advance(0.65)  # two whole runs and a bit
    ref = integrate(build_system(np.array([DESIGN]), SHORT), dt=1e-3)
    n, dt, _ = run_grid(SHORT, 1e-3)
    for run in (0, 1):
        got = [x for x in samples if x.run == run]
        idx = [_index(x, dt) for x in got]
        assert idx[0] == 0 and idx[-1] == n and idx[1] == 7
        assert [x.tip_deflection for x in got] == [float(ref.u[0, i]) for i in idx]  # bitwise
        assert [x.tip_rate for x in got] == [float(ref.ud[0, i]) for i in idx]
        offset = got[0].hub_angle
        assert [x.hub_angle - offset for x in got] == pytest.approx([float(ref.phi[0, i]) for i in idx], abs=1e-12)
    # the second run starts from rest where the first one stopped
    first, second = [x for x in samples if x.run == 0], [x for x in samples if x.run == 1]
    assert second[0].hub_angle == pytest.approx(first[-1].hub_angle)
    assert second[0].tip_deflection == 0.0


def test_simulator_random_parameters_are_seeded_per_run():
    s = SimulatorSettings(params=SHORT, dt=1e-3, random_parameters=True, seed=7)
    core = SimulatorCore(s)
    samples = core.advance(0.35)
    run1 = [x for x in samples if x.run == 1]
    dim = UncertaintyModel(SHORT).dim  # the inputs' standard normal variables
    u1 = run_draw(7, 1, dim)
    assert np.array_equal(core.run.u, u1)
    ref = integrate(build_system(np.array([s.design.to_array()]), SHORT, u1[None]), dt=1e-3)
    dt = core.run.dt
    assert [x.tip_deflection for x in run1] == [float(ref.u[0, _index(x, dt)]) for x in run1]
    assert not np.array_equal(run_draw(7, 0, dim), u1)
    assert "youngs_modulus=" in core.run.describe()


def test_torque_command_adds_and_times_out():
    s = SimulatorSettings(params=SHORT, dt=1e-3, repeat=False, torque_timeout=0.05)
    core = SimulatorCore(s)
    core.advance(0.3)  # the run is over: free vibration, no feed-forward torque
    core.command(0.25)
    out = core.advance(0.02)
    assert out[-1].torque == 0.25
    out = core.advance(0.1)
    assert out[-1].torque == 0.0
    with pytest.raises(ValueError):
        core.command(float("nan"))


def test_replayed_runs_and_a_command_during_one_equal_plain_integration():
    """Runs without random inputs repeat the first one's states (reuse_runs); a torque
    command in a replayed run, and a change of design, go back to integrating."""
    base = dict(params=SHORT, design=Design(*DESIGN), dt=1e-3, publish_every=5)
    fields = ("run", "time_from_start", "hub_angle", "hub_rate", "torque", "tip_deflection", "tip_rate")

    def script(core):
        out = core.advance(0.62)  # runs 0 and 1 and the start of 2
        core.command(0.05)  # during run 2: a replay leaves the standard run
        out += core.advance(0.2)
        core.settings.design = Design(3e-5, 0.0025, 0.029)  # applies from the next run
        out += core.advance(0.6)
        return [tuple(getattr(x, f) for f in fields) for x in out]

    reused, plain = SimulatorCore(SimulatorSettings(**base)), SimulatorCore(SimulatorSettings(**base, reuse_runs=False))
    got, ref = script(reused), script(plain)
    assert got == ref  # bitwise, every published field
    assert {r[0] for r in got} >= {0, 1, 2, 3, 4}
    by_run = {k: {r[1]: r[5] for r in got if r[0] == k} for k in (1, 2)}
    common = sorted(set(by_run[1]) & set(by_run[2]))
    assert by_run[1][common[0]] == by_run[2][common[0]]  # run 2 starts as the standard run ...
    assert any(by_run[1][t] != by_run[2][t] for t in common)  # ... and the command changed it


def test_link_points_end_at_the_tip():
    s = SimulatorSettings(params=SHORT, dt=1e-3)
    core = SimulatorCore(s)
    x = core.advance(0.1)[-1]
    pts = link_points(x.q, 1.0, 4, x.hub_angle)
    assert pts[0] == pytest.approx([0.0, 0.0])
    assert pts[-1] == pytest.approx(list(x.tip_position), abs=1e-15)
    assert len(pts) == 4 * 8 + 1


def test_no_two_samples_share_an_instant_and_the_hub_angle_is_continuous():
    """Across repeated runs, a start_manoeuvre mid-run and a reset, sample times increase
    strictly (stamps are made from them), and until the reset the hub angle never jumps:
    it is not wrapped (the slews turn the hub past pi within these runs)."""
    core = SimulatorCore(SimulatorSettings(params=SHORT, dt=1e-3, publish_every=5))
    out = core.advance(1.25)  # runs 0 .. 3 and part of 4
    core.start_run()  # mid-run, right after a sample
    out += core.advance(0.4)
    before_reset = len(out)
    core.reset()
    out += core.advance(0.35)
    t = np.array([x.sim_time for x in out])
    assert np.all(np.diff(t) > 0)
    phi = np.array([x.hub_angle for x in out[:before_reset]])
    max_step = max(abs(x.hub_rate) for x in out) * 6 * 1e-3  # what the rate allows between two samples
    assert np.max(np.abs(np.diff(phi))) <= max_step
    assert phi.max() > np.pi
    assert out[before_reset].hub_angle == 0.0 and out[before_reset].run == 0


def test_a_huge_torque_command_is_clipped_and_a_divergence_restarts_where_the_hub_was():
    core = SimulatorCore(SimulatorSettings(params=SHORT, dt=1e-3, repeat=False))
    assert core.command(1e9) == core.settings.max_torque_command == 10.0
    out = core.advance(0.3)
    assert all(np.isfinite([x.hub_angle, x.tip_deflection, x.hub_rate]).all() for x in out)
    assert not core.events
    # with the clip lifted, 1e9 N m makes the integration diverge: a new run from rest
    # where the hub was, the command dropped, the angle continuous
    core.update(max_torque_command=1e12)
    run_before = core.run.index
    core.command(1e9)
    out = core.advance(0.05)
    assert core.events and "diverged" in core.events[0]
    assert all(np.isfinite([x.hub_angle, x.tip_deflection, x.hub_rate]).all() for x in out)
    assert core.run.index == run_before + 1 and core.command_torque() is None
    k = next(i for i, x in enumerate(out) if x.run == core.run.index)
    assert out[k].time_from_start == 0.0 and out[k].hub_rate == 0.0
    assert abs(out[k].hub_angle - out[k - 1].hub_angle) < 1.0  # no jump back to 0 rad
    with pytest.raises(ValueError):
        core.update(max_torque_command=0.0)


def test_a_design_that_diverges_by_itself_is_held_at_rest_not_restarted_for_ever():
    """h = 10 um (inside the parameter's range) diverges within 2 ms of every run: after
    MAX_DIVERGED_RUNS runs in a row the link is held at rest, said once, instead of a
    warning per restart for ever (52 a second were logged); new settings resume."""
    core = SimulatorCore(SimulatorSettings(params=SHORT, dt=1e-3, design=Design(2e-5, 1e-5, 0.028)))
    out = core.advance(3.0)
    assert core.halted and len(core.events) == MAX_DIVERGED_RUNS + 1
    assert "holding the link at rest" in core.events[-1]
    core.events.clear()
    core.command(1.0)  # ignored while held
    runs = core.run_count
    out = core.advance(1.0)
    assert not core.events and out and all(x.tip_deflection == 0.0 and x.hub_rate == 0.0 for x in out)
    assert np.all(np.diff([x.sim_time for x in out]) > 0)
    assert core.run_count == runs  # no new runs (nor new random draws) while held
    core.update(publish_every=2)  # not a change of what is simulated: still held
    assert core.halted
    core.update(design=Design(2e-5, 0.002, 0.028))
    assert not core.halted
    out = core.advance(1.0)
    assert not core.events and max(abs(x.tip_deflection) for x in out) > 1e-4  # vibrating again
    core.update(design=Design(2e-5, 1e-5, 0.028))
    core.advance(3.0)
    assert core.halted
    core.start_manoeuvre()
    assert not core.halted
    # a controller streaming commands (0 N m at 50 Hz) does not keep it restarting for ever
    core.events.clear()
    for _ in range(150):
        core.command(0.0)
        core.advance(0.02)
    assert core.halted and len(core.events) == MAX_DIVERGED_RUNS + 1


def test_reset_returns_to_rest_at_zero():
    core = SimulatorCore(SimulatorSettings(params=SHORT, dt=1e-3))
    core.advance(0.5)
    info = core.reset()
    assert info.index == 0 and core.hub_angle == 0.0 and core.time_from_start == 0.0


# ----------------------------------------------------------------------------- requests
@pytest.mark.parametrize("design, reason", [
    ([float("nan"), 0.002, 0.028], "finite"),
    ([2e-5, float("inf"), 0.028], "finite"),
    ([2e-5, -0.002, 0.028], "> 0"),
    ([0.0, 0.002, 0.028], "> 0"),
    ([2e-5, 0.002, 5.0], "not physical"),
    ([1e9, 0.002, 0.028], "not physical"),
])
def test_bad_designs_are_refused(design, reason):
    with pytest.raises(cv.RequestError, match=reason):
        cv.reliability_query(design)


@pytest.mark.parametrize("kw, reason", [
    ({"method": "sorm"}, "unknown method"),
    ({"fidelity": "exact"}, "unknown fidelity"),
    ({"uncertainty": "fuzzy"}, "unknown uncertainty"),
    ({"method": "mcs", "samples": 10**9}, "more than this node allows"),
    ({"method": "lhs", "samples": 1}, ">= 2"),
    ({"seed": -5}, "seed"),
    ({"method": "x" * 10000}, "unknown method"),
])
def test_bad_options_are_refused(kw, reason):
    with pytest.raises(cv.RequestError, match=reason) as err:
        cv.reliability_query(DESIGN, **kw)
    assert len(str(err.value)) < 300


def test_defaults_fill_empty_fields():
    d = cv.ServiceDefaults(method="lhs", samples=500, seed=3, fidelity="linear", uncertainty="field")
    q = cv.reliability_query(DESIGN, "", 0, -1, "", "", defaults=d)
    assert (q.method, q.samples, q.seed, q.uncertainty) == ("lhs", 500, 3, "field")
    q = cv.reliability_query(DESIGN, "FORM", 123, 9, "nonlinear", "lumped", defaults=d)
    assert (q.method, q.samples, q.seed, q.fidelity) == ("form", None, 9, "nonlinear")
    dq = cv.designs_query([DESIGN, DESIGN], True, defaults=d)
    assert dq.designs.shape == (2, 3) and dq.sigma_samples == 100 and dq.compute_reliability
    with pytest.raises(cv.RequestError, match="no designs"):
        cv.designs_query(np.zeros((0, 3)))
    with pytest.raises(cv.RequestError, match="at most"):
        cv.designs_query([DESIGN] * 3, defaults=cv.ServiceDefaults(max_designs=2))


def test_nonlinear_requests_are_bounded_by_their_work():
    """A nonlinear run costs about 500 linear ones (bench_model measures 540x): 200,000
    nonlinear samples (exactly max_samples) were accepted and ran about 35 minutes."""
    with pytest.raises(cv.RequestError, match="runs of the nonlinear model") as err:
        cv.reliability_query(DESIGN, "mcs", 200_000, 0, "nonlinear", "lumped")
    assert "10000 nonlinear ones" in str(err.value) and len(str(err.value)) < 300
    q = cv.reliability_query(DESIGN, "mcs", 10_000, 0, "nonlinear", "lumped")  # 10,000 x 500 = the limit
    assert q.samples == 10_000
    assert cv.reliability_query(DESIGN, "mcs", 200_000, 0, "linear", "lumped").samples == 200_000
    assert len(cv.reliability_query([DESIGN] * 200, "form", 0, 0, "nonlinear", "lumped").designs) == 200
    with pytest.raises(cv.RequestError, match="about 50 runs of the nonlinear model"):
        cv.designs_query([DESIGN] * 201, True, "form", 0, 0, "nonlinear", "lumped")


def test_a_designs_request_without_reliability_is_not_bounded_by_reliability_work():
    # the optimiser sends method, samples and fidelity with every request, also when it
    # asks for objectives only: no sample or work limit applies to work not done
    q = cv.designs_query([DESIGN] * 201, False, "form", 0, 0, "nonlinear", "lumped", quantities=["mass"])
    assert len(q.designs) == 201 and not q.compute_reliability
    assert cv.designs_query([DESIGN] * 400, False, "mcs", 15000, 0, "linear", "lumped", quantities=["mass"],
                            seconds_per_run=1.0).reliability.samples == 15000
    with pytest.raises(cv.RequestError, match="samples is more than this node allows"):
        cv.designs_query([DESIGN] * 400, True, "mcs", 15000, 0, "linear", "lumped")


# ----------------------------------------------------------------------------- splitting
def test_balanced_chunks():
    assert balanced_chunks(45, 2) == [(0, 23), (23, 45)]
    assert balanced_chunks(2, 5) == [(0, 1), (1, 2)]
    assert balanced_chunks(7, 3) == [(0, 3), (3, 5), (5, 7)]


def test_gather_retries_a_lost_servers_share():
    g = Gather(45, ["a", "b"], now=0.0)
    first = g.start(0.0)
    assert [(x.server, x.lo, x.hi) for x in first] == [("a", 0, 23), ("b", 23, 45)]
    assert g.on_result(first[1].token, "B", 1.0)
    again = g.server_lost("a", 1.5)
    assert [(x.server, x.lo, x.hi) for x in again] == [("b", 0, 23)]
    assert g.on_result(again[0].token, "A", 2.5)
    assert not g.on_result(first[0].token, "late", 2.6)  # a duplicate
    assert g.complete and g.results() == ["A", "B"]
    assert g.answered_by() == {"b": 45}
    # an answer of a given-up attempt still counts if it comes first
    g = Gather(4, ["a", "b"], now=0.0)
    a, b = g.start(0.0)
    (retry,) = g.on_failure(a.token, "timeout", 1.0)
    assert g.on_result(a.token, "A-late", 1.1) and not g.on_result(retry.token, "A", 1.2)


def test_gather_backs_up_a_straggler_and_drops_duplicates():
    g = Gather(20, ["a", "b"], now=0.0, slack=2.0, min_wait=1.0)
    a, b = g.start(0.0)
    g.on_result(b.token, "B", 1.0)  # 0.1 s per design
    assert g.poll(2.0) == []  # 2 s < 2 * 0.1 * 10 + 1
    backup = g.poll(3.5)
    assert len(backup) == 1 and backup[0].server == "b" and backup[0].backup
    assert g.on_result(backup[0].token, "A-by-b", 4.0)
    assert not g.on_result(a.token, "A-by-a", 5.0)
    assert g.results() == ["A-by-b", "B"]


def test_gather_fails_after_max_attempts_and_waits_without_servers():
    g = Gather(4, ["a"], now=0.0, max_attempts=2, call_timeout=10.0)
    (a,) = g.start(0.0)
    retry = g.poll(11.0)  # timed out: retried on the same (only) server
    assert [x.server for x in retry] == ["a"]
    g.on_failure(retry[0].token, "broken", 12.0)
    assert g.failed and "2 times" in g.error
    g2 = Gather(4, ["a"], now=0.0)
    (a,) = g2.start(0.0)
    assert g2.server_lost("a", 1.0) == [] and g2.waiting_for_server
    g2.add_server("c")
    (c,) = g2.poll(2.0)
    assert c.server == "c" and not g2.waiting_for_server


def test_quantities_roundtrip_of_objectives_fields():
    from flexrbo_ros.model import objectives

    obj = objectives.evaluate(np.array([DESIGN, [3e-5, 0.0025, 0.027]]), SHORT, sigma_samples=10)
    fields = [cv.objectives_fields(obj, k) for k in range(2)]
    q = cv.quantities_of(fields)
    assert np.array_equal(q["mass"], obj.mass) and np.array_equal(q["designs"], obj.designs)
    assert all(math.isnan(v) for v in q["reliability"])
    rec = cv.objectives_record(fields[0])
    assert rec == obj.records()[0]
    assert all(math.isnan(v) for v in q["reliability_converged"])  # not computed: NaN, not False
    # only some quantities asked for (h1, h2 not computed): feasibility is unknown, not False
    part = cv.values_fields(obj.designs, {"mass": obj.mass}, None, 0)
    assert part["feasible"] is False and cv.objectives_record(part)["feasible"] is None


# ----------------------------------------------------------------------------- optimise goals
def test_fields_left_out_of_a_request_or_goal_mean_the_defaults():
    """ros2 service call / ros2 action send_goal fill the fields a user leaves out with the
    interface's defaults: the seeds must then mean "the default" (-1), not seed 0."""
    from flexrbo_interfaces.action import Optimise
    from flexrbo_interfaces.srv import EvaluateDesigns, EvaluateReliability

    from flexrbo_ros.nodes.rosutil import to_dict

    d = cv.ServiceDefaults(method="lhs", samples=500, seed=3)
    req = EvaluateReliability.Request()
    q = cv.reliability_query(DESIGN, req.method, req.samples, req.seed, req.fidelity, req.uncertainty, defaults=d)
    assert q.seed == 3
    req = EvaluateDesigns.Request()
    assert (req.seed, req.sigma_seed) == (-1, -1)
    goal = to_dict(Optimise.Goal(problem="II-d"))
    job = cv.optimise_job(**{k: goal[k] for k in OptimiserNode.GOAL_FIELDS}, output_root="/tmp/r")
    assert job.settings.seed == 1 and job.evaluation.seed == 0  # flexrbo optimise's defaults


def test_optimise_goals_take_the_in_process_defaults_and_refuse_with_a_reason():
    job = cv.optimise_job("II-d", output_root="/tmp/r")
    assert (job.settings.population, job.settings.generations, job.settings.seed) == (45, 100, 1)
    assert job.settings.crossover_prob == 0.8 and job.evaluation.method == "form" and job.evaluation.seed == 0
    assert job.output_dir == "/tmp/r/II-d" and job.plots and not job.resume and not job.resume_generations
    # resume with generations left at 0: the checkpoint's total, not the default 100
    assert cv.optimise_job("II-d", resume=True, output_root="/tmp/r").resume_generations
    assert not cv.optimise_job("II-d", generations=7, resume=True, output_root="/tmp/r").resume_generations
    job = cv.optimise_job("i-b", 0.33, 10, 3, 7, "lhs", "", "", False, 500, 4, "field", 0.9, True)
    assert job.spec.name == "I-b" and job.spec.min_reliability == 0.33 and job.output_dir.endswith("I-b_R0.33")
    assert (job.evaluation.samples, job.evaluation.seed, job.evaluation.uncertainty) == (500, 4, "field")
    assert not job.plots and job.settings.crossover_prob == 0.9
    for kw, reason in [({"problem": ""}, "no problem"), ({"problem": "IV-a"}, "unknown problem"),
                       ({"problem": "II-d", "min_reliability": 0.5}, "no bound"),
                       ({"problem": "I-a", "min_reliability": float("nan")}, "finite"),
                       ({"problem": "I-a", "population": 3}, "population"),
                       ({"problem": "I-a", "samples": 100}, "sampling methods"),
                       ({"problem": "I-a", "method": "sorm"}, "unknown method"),
                       ({"problem": "I-a", "seed": -3}, "seed")]:
        with pytest.raises(cv.RequestError, match=reason):
            cv.optimise_job(**kw)


def test_solution_fields_of_the_result_json():
    sol = {"design": DESIGN, "mass": 0.65, "actuator_power": 1.2, "sigma_omega1": 16.0, "reliability": 0.4,
           "static_tip_deflection": 0.0013, "omega1": 455.0, "constraints": {"h1": -7e-4, "h2": -385.0},
           "feasible": True}
    f = cv.solution_fields(sol)
    assert f["design"] == {"hub_inertia": 2e-5, "thickness": 0.002, "width": 0.028}
    assert f["reliability"] == 0.4 and f["h2"] == -385.0 and f["feasible"] and f["within_bounds"]
    assert math.isnan(f["omega2"]) and math.isnan(f["beta"])


# ----------------------------------------------------------------------------- config
def test_config_file_lists_every_parameter_with_its_default():
    """config/flexrbo.yaml lists every declared parameter of every node and nothing else,
    with its declared default (tests/test_declarations.py checks it is the generated file)."""
    from pathlib import Path

    import yaml

    from flexrbo_ros.service.declarations import CONFIG_SECTIONS, MODEL_OPTIONS

    repo = Path(__file__).resolve().parents[2]
    cfg = yaml.safe_load((repo / "config" / "flexrbo.yaml").read_text())
    shared = set(cfg["/**"]["ros__parameters"]) | {"model_overrides"}  # commented out: a string array
    for section, options in CONFIG_SECTIONS.items():
        declared = set(options.names)
        listed = set(cfg[section]["ros__parameters"]) | shared
        assert declared and declared <= listed, (section, sorted(declared - listed))
        assert not set(cfg[section]["ros__parameters"]) - declared, (section, "listed but not declared")
        for o in options:
            if o.name not in MODEL_OPTIONS.names:
                assert cfg[section]["ros__parameters"][o.name] == o.default, (section, o.name)
