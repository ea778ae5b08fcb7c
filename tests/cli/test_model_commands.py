"""`flexrbo evaluate` and `flexrbo simulate`, in-process: output equals the library, bad
input is one line on stderr with exit status 2."""

import csv
import json

import numpy as np
import pytest

from flexrbo_ros.cli.main import main
from flexrbo_ros.model import objectives
from flexrbo_ros.model.parameters import ManipulatorParameters

DESIGN = ["2e-5", "0.0025", "0.029"]


def run_json(capsys, *argv):
    assert main(list(argv)) == 0
    return json.loads(capsys.readouterr().out)


def test_evaluate_json_equals_the_library(capsys):
    out = run_json(capsys, "evaluate", "--design", *DESIGN, "--json")
    ref = objectives.evaluate(np.array([[2e-5, 0.0025, 0.029]]), ManipulatorParameters()).record(0)
    assert set(out) >= {"mass", "actuator_power", "static_tip_deflection", "omega1", "omega2", "sigma_omega1",
                        "residual_vibration", "constraints", "feasible", "within_bounds"}
    for k in ("mass", "actuator_power", "omega1", "sigma_omega1", "residual_vibration"):
        assert out[k] == pytest.approx(ref[k], rel=1e-12)
    assert out["constraints"] == pytest.approx(ref["constraints"])


def test_evaluate_takes_overrides_and_yaml(capsys, tmp_path):
    y = tmp_path / "p.yaml"
    y.write_text("manoeuvre:\n  angle: 0.5\n")
    a = run_json(capsys, "evaluate", "--design", *DESIGN, "--json", "--params", str(y))
    b = run_json(capsys, "evaluate", "--design", *DESIGN, "--json", "--set", "manoeuvre.angle=0.5")
    c = run_json(capsys, "evaluate", "--design", *DESIGN, "--json")
    assert a["residual_vibration"] == pytest.approx(b["residual_vibration"], rel=1e-12)
    # delta is linear in the slew angle for the linear model
    assert a["residual_vibration"] == pytest.approx(0.5 * c["residual_vibration"], rel=1e-6)


@pytest.mark.parametrize("argv,needle", [
    (["evaluate", "--design", "2e-5", "-0.001", "0.029"], "thickness"),
    (["evaluate", "--design", "2e-5", "nan", "0.029"], "thickness"),
    (["evaluate", "--design", *DESIGN, "--set", "material.density=-3"], "density"),
    (["evaluate", "--design", *DESIGN, "--set", "nosuch.x=1"], "nosuch"),
    (["evaluate", "--design", *DESIGN, "--set", "novalue"], "GROUP.NAME=VALUE"),
    (["evaluate", "--design", *DESIGN, "--params", "/nonexistent.yaml"], "nonexistent"),
    (["simulate", "--design", *DESIGN, "--samples", "-1", "--out", "/tmp/x"], "--samples"),
    # absurd sizes: refused before the model asks for many GiB
    (["evaluate", "--design", "2e-5", "0.0025", "1e6"], "not physical"),
    (["evaluate", "--design", "2e-5", "1e-100", "0.029"], "not physical"),
    (["evaluate", "--design", *DESIGN, "--set", "material.youngs_modulus=7e25"], "outside what this model describes"),
    (["evaluate", "--design", *DESIGN, "--set", "material.youngs_modulus=1e-300"], "outside what this model describes"),
    (["evaluate", "--design", "2e-5", "1", "1", "--set", "material.youngs_modulus=1e13",  # each value in range,
      "--set", "material.density=10"], "grid points"),  # not together: the peak search refuses
    (["simulate", "--design", *DESIGN, "--dt", "1e-9", "--out", "/tmp/x"], "time steps"),
    (["evaluate", "--design", *DESIGN, "--sigma-samples", "100000000"], "--sigma-samples"),
    # a negative number in scientific notation is a value (then refused), not an option
    (["evaluate", "--design", "-2e-5", "0.0025", "0.029"], "hub_inertia must be > 0"),
    (["evaluate", "--design", *DESIGN, "--seed", "-1"], "--seed"),
    (["evaluate", "--design", *DESIGN, "--bogus"], "unrecognized arguments"),
    (["evaluate", "--design", *DESIGN, "--set", "uncertainty.n_kl=true"], "n_kl"),  # a bool is not a count
    (["evaluate", "--design", *DESIGN, "--set", "manoeuvre.angle=1e300"], "outside what this model describes"),
    (["evaluate", "--design", *DESIGN, "--set", "manoeuvre.torque_samples=abc"], "torque_samples"),
])
def test_bad_input_is_one_line_and_exit_2(capsys, argv, needle):
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.startswith("flexrbo: error:") and err.count("\n") == 1 and needle in err
    assert "Traceback" not in err


def test_integer_options_take_integer_valued_scientific_notation(capsys):
    a = run_json(capsys, "evaluate", "--design", *DESIGN, "--json", "--sigma-samples", "1e2")
    b = run_json(capsys, "evaluate", "--design", *DESIGN, "--json", "--sigma-samples", "100")
    assert a == b
    assert main(["evaluate", "--design", *DESIGN, "--sigma-samples", "1.5e1x"]) == 2
    assert main(["evaluate", "--design", *DESIGN, "--sigma-samples", "12.5"]) == 2


def test_scientific_notation_is_a_number_in_set_and_params(capsys, tmp_path):
    """YAML 1.1 reads 7e10 as a string; the CLI reads it as the number SI users mean."""
    y = tmp_path / "p.yaml"
    y.write_text("material:\n  youngs_modulus: 6e10\nlimits:\n  vibration: 1e-3\n")
    a = run_json(capsys, "evaluate", "--design", *DESIGN, "--json", "--params", str(y))
    b = run_json(capsys, "evaluate", "--design", *DESIGN, "--json", "--set", "material.youngs_modulus=6e10",
                 "--set", "limits.vibration=1e-3")
    c = run_json(capsys, "evaluate", "--design", *DESIGN, "--json", "--set", "material.youngs_modulus=6.0e+10",
                 "--set", "limits.vibration=0.001")
    d = run_json(capsys, "evaluate", "--design", *DESIGN, "--json")
    assert a == b == c
    # omega_1 scales with sqrt(E): 6e10 against the default's
    E0 = ManipulatorParameters().material.youngs_modulus
    assert a["omega1"] == pytest.approx(d["omega1"] * np.sqrt(6e10 / E0), rel=1e-9)


def test_evaluate_refuses_a_non_finite_result(capsys, monkeypatch):
    """The last guard: parameters each in range can still combine into an overflow."""
    import flexrbo_ros.model.objectives as obj

    real = obj.evaluate

    def overflowing(*a, **k):
        out = real(*a, **k)
        out.actuator_power[:] = np.inf
        return out

    monkeypatch.setattr(obj, "evaluate", overflowing)
    assert main(["evaluate", "--design", *DESIGN]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "actuator_power came out non-finite" in err


@pytest.mark.parametrize("exc, code, needle", [
    (MemoryError("Unable to allocate 346. GiB"), 2, "not enough memory (Unable to allocate 346. GiB)"),
    (OSError(28, "No space left on device"), 2, "No space left on device"),
])
def test_resource_errors_are_one_line(capsys, monkeypatch, exc, code, needle):
    import flexrbo_ros.cli.evaluate as ev

    def boom(args):
        raise exc

    monkeypatch.setattr(ev, "run", boom)
    assert main(["evaluate", "--design", *DESIGN]) == code
    err = capsys.readouterr().err
    assert err.startswith("flexrbo: error:") and err.count("\n") == 1 and needle in err


def test_simulate_writes_histories_with_envelopes_and_plots(capsys, tmp_path):
    out = run_json(capsys, "simulate", "--design", *DESIGN, "--samples", "6", "--fidelity", "linear",
                   "--dt", "1e-3", "--out", str(tmp_path), "--json")
    with open(tmp_path / "simulation.csv") as f:
        rows = list(csv.DictReader(f))
    assert set(rows[0]) == {"t", "phi", "phi_dot", "tau", "u_tip", "u_tip_min", "u_tip_max"}
    t = np.array([float(r["t"]) for r in rows])
    lo, hi = (np.array([float(r[k]) for r in rows]) for k in ("u_tip_min", "u_tip_max"))
    assert np.all(lo <= hi)
    assert t[-1] == pytest.approx(1.5)
    # rest-to-rest: the hub ends at the slew angle, at rest
    phi = np.array([float(r["phi"]) for r in rows])
    assert phi[-1] == pytest.approx(ManipulatorParameters().manoeuvre.angle, rel=1e-3)
    for name in ("tip_deflection.png", "frf.png", "frf.csv"):
        assert (tmp_path / name).stat().st_size > 0
    with open(tmp_path / "frf.csv") as f:
        frf_rows = list(csv.DictReader(f))
    assert {"omega", "tip_receptance", "hub_receptance", "hub_receptance_min", "hub_receptance_max"} <= set(frf_rows[0])
    # far below omega_1 the hub receptance is the rigid body's 1/(J w^2)
    p = ManipulatorParameters()
    J = 2e-5 + p.material.density * 0.0025 * 0.029 * p.link.length**3 / 3 + p.tip.mass * p.link.length**2
    w0, h0 = float(frf_rows[0]["omega"]), float(frf_rows[0]["hub_receptance"])
    assert h0 == pytest.approx(1 / (J * w0**2), rel=1e-3)
    assert out["delta_min"] <= out["delta_max"]
    # --samples N: N random samples beside the mean inputs (one sample gives an envelope too)
    one = run_json(capsys, "simulate", "--design", *DESIGN, "--samples", "1", "--dt", "1e-3", "--out",
                   str(tmp_path / "one"), "--json", "--no-plots")
    assert one["samples"] == 1 and one["reliability_of_samples"] in (0.0, 1.0)
    assert one["delta_min"] == one["delta_max"] != one["delta_mean_inputs"]
