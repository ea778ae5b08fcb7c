"""One declaration per option: every front end renders the same table.

For every option of the requests, the goal and the nodes (flexrbo_ros.service.declarations)
and of the library settings they come from, the argparse flag, the ROS parameter
descriptor, the interface field (msg_defs/, as built) and the entry of config/flexrbo.yaml
agree in name, default and range. Nothing here lists an option by hand: the test walks the
tables, so an option added to one front end only fails it.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import pytest
import yaml

from flexrbo_ros.cli.main import build_parser
from flexrbo_ros.optimisation.settings import EVALUATION_OPTIONS, OPTIMISER_OPTIONS
from flexrbo_ros.service import declarations as d

REPO = Path(__file__).resolve().parents[2]


def _subparser(parser: argparse.ArgumentParser, *path: str) -> argparse.ArgumentParser:
    for name in path:
        sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
        parser = sub.choices[name]
    return parser


def _action(parser: argparse.ArgumentParser, dest: str) -> argparse.Action:
    return next(a for a in parser._actions if a.dest == dest)


def _accepts(action: argparse.Action, value) -> bool:
    try:
        action.type(repr(value) if isinstance(value, float) else str(value))
    except argparse.ArgumentTypeError:
        return False
    return True


def _check_flag(parser, opt, default):
    a = _action(parser, opt.name)
    assert a.default == default, (parser.prog, opt.name, a.default, default)
    if opt.type is bool:
        assert isinstance(a, argparse._StoreTrueAction), opt.name
        return
    if opt.choices:
        assert set(opt.choices) <= set(a.choices), (opt.name, a.choices)
    if opt.type in (int, float):
        step = 1 if opt.type is int else max(1e-9, abs(opt.lo or 1) * 1e-6)
        if opt.lo is not None:
            assert _accepts(a, opt.lo) and (_accepts(a, opt.lo - step) == (opt.lo - step == default)), opt.name
        if opt.hi is not None:
            assert _accepts(a, opt.hi) and not _accepts(a, opt.hi + max(step, abs(opt.hi) * 1e-6)), opt.name


#: (subcommand path, options it takes, True when it sends fields empty for the server's defaults)
COMMANDS = [
    (("call", "reliability"), d.RELIABILITY_REQUEST, True),
    (("call", "designs"), d.DESIGNS_REQUEST.without("skip_infeasible_reliability"), True),
    (("reliability",), EVALUATION_OPTIONS.only("method", "samples", "seed", "fidelity", "uncertainty"), False),
    (("optimise",), OPTIMISER_OPTIONS.only("population", "seed", "crossover_prob"), False),
    (("optimise",), EVALUATION_OPTIONS.only("method", "samples", "uncertainty", "fidelity"), False),
    (("demo",), OPTIMISER_OPTIONS.only("population", "generations", "seed"), False),
    (("paper",), OPTIMISER_OPTIONS.only("seed"), False),
]


@pytest.mark.parametrize("path, options, server_default", COMMANDS, ids=[" ".join(c[0]) for c in COMMANDS])
def test_flags_are_rendered_from_the_declarations(path, options, server_default):
    parser = _subparser(build_parser(), *path)
    for opt in options:
        _check_flag(parser, opt, opt.unset if server_default and opt.unset is not None else opt.default)


def test_call_optimise_flags_are_the_goal_fields():
    parser = _subparser(build_parser(), "call", "optimise")
    for opt in d.OPTIMISE_GOAL:
        if opt.name not in ("problem", "min_reliability", "output_dir"):
            empty_total = opt.name in ("generations", "samples")  # 0: the checkpoint's total, the library's count
            _check_flag(parser, opt, opt.unset if empty_total else opt.default)


def _interface_fields(msg) -> dict:
    return {name: getattr(msg, name) for name in msg.get_fields_and_field_types()}


IDL_TYPES = {"string": str, "boolean": bool, "double": float, "uint32": int, "int64": int, "sequence<string>": list}


@pytest.mark.parametrize("table, make, skip", [
    (d.RELIABILITY_REQUEST, "EvaluateReliability", ("design",)),
    (d.DESIGNS_REQUEST, "EvaluateDesigns", ("designs",)),
    (d.OPTIMISE_GOAL, "Optimise", ()),
])
def test_interface_fields_are_the_declared_options(table, make, skip):
    """The built interface (msg_defs/) has exactly the table's fields, in its order, of its
    types, and a field left out holds the option's empty value (its IDL default)."""
    from flexrbo_interfaces.action import Optimise
    from flexrbo_interfaces.srv import EvaluateDesigns, EvaluateReliability

    msg = {"EvaluateReliability": EvaluateReliability.Request, "EvaluateDesigns": EvaluateDesigns.Request,
           "Optimise": Optimise.Goal}[make]()
    types = {k: v for k, v in msg.get_fields_and_field_types().items() if k not in skip}
    assert list(types) == list(table.names)
    for opt in table:
        assert IDL_TYPES[types[opt.name]] is opt.type, (opt.name, types[opt.name])
        empty = opt.unset if opt.unset is not None else opt.default
        assert _interface_fields(msg)[opt.name] == empty, opt.name
        if types[opt.name] == "uint32":
            assert opt.hi is None or opt.hi <= d.UINT32_MAX


@pytest.mark.parametrize("section", list(d.CONFIG_SECTIONS))
def test_node_parameters_are_declared_from_the_tables(section):
    """Each node declares exactly its table, each parameter with the declared default,
    type, read-only flag and range (rclpy enforces the range)."""
    import rclpy
    from rclpy.context import Context
    from rclpy.node import Node

    from flexrbo_ros.nodes.rosutil import declare_options

    table = d.CONFIG_SECTIONS[section]
    ctx = Context()
    rclpy.init(context=ctx)
    try:
        node = Node("declarations_test", context=ctx, automatically_declare_parameters_from_overrides=False)
        values = declare_options(node, table)
        for opt in table:
            desc = node.describe_parameter(opt.name)
            assert values[opt.name] == opt.default, opt.name
            assert desc.read_only == opt.read_only, opt.name
            ranges = list(desc.integer_range) + list(desc.floating_point_range)
            if opt.type in (int, float) and opt.hi is not None:
                assert ranges and ranges[0].to_value == opt.hi, opt.name
                low = opt.lo if opt.unset is None else min(opt.lo, opt.unset)
                assert ranges[0].from_value == low, opt.name
            if opt.choices:
                assert all(c in desc.additional_constraints for c in opt.choices), opt.name
        node.destroy_node()
    finally:
        ctx.try_shutdown()


def test_the_parameter_file_is_generated_from_the_tables():
    """config/flexrbo.yaml is the generated file, and every entry is its option's default."""
    text = (REPO / "config" / "flexrbo.yaml").read_text()
    assert text == d.parameter_file(), "regenerate: python -m flexrbo_ros.service.declarations > config/flexrbo.yaml"
    cfg = yaml.safe_load(text)
    for section, table in d.CONFIG_SECTIONS.items():
        for opt in table:
            where = cfg["/**"] if opt.name in d.MODEL_OPTIONS.names else cfg[section]
            if opt.type is not list:
                assert where["ros__parameters"][opt.name] == opt.default, (section, opt.name)
