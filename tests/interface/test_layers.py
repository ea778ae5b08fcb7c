"""The layers keep to themselves: the library (model, reliability, optimisation) imports no
front end and no rclpy, the service layer and the report no ROS front end, the nodes and
the client no CLI. Read from the sources' import statements (module-level and inside
functions)."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parents[2] / "flexrbo_ros"
FRONT_ENDS = ("flexrbo_ros.nodes", "flexrbo_ros.cli", "flexrbo_ros.client")
#: layer -> the imports it must not make
FORBIDDEN = {
    "model": FRONT_ENDS + ("flexrbo_ros.service", "flexrbo_ros.report", "rclpy"),
    "reliability": FRONT_ENDS + ("flexrbo_ros.service", "flexrbo_ros.report", "rclpy"),
    "optimisation": FRONT_ENDS + ("flexrbo_ros.service", "flexrbo_ros.report", "rclpy"),
    "service": FRONT_ENDS + ("rclpy",),
    "report": FRONT_ENDS + ("rclpy",),
    "nodes": ("flexrbo_ros.cli", "flexrbo_ros.client"),
    "client": ("flexrbo_ros.cli", "flexrbo_ros.nodes"),
}


def _imports(path: Path) -> set[str]:
    tree = ast.parse(path.read_text())
    package = ".".join(path.relative_to(PACKAGE.parent).with_suffix("").parts[:-1])
    out = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            out |= {a.name for a in node.names}
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:  # relative: resolved against this module's package
                parts = package.split(".")
                base = ".".join(parts[: len(parts) - node.level + 1] + ([base] if base else []))
            out.add(base)
    return out


@pytest.mark.parametrize("layer", list(FORBIDDEN))
def test_a_layer_imports_nothing_above_it(layer):
    bad = {}
    for path in sorted((PACKAGE / layer).rglob("*.py")):
        hits = [m for m in _imports(path) for f in FORBIDDEN[layer] if m == f or m.startswith(f + ".")]
        if hits:
            bad[str(path.relative_to(PACKAGE))] = sorted(hits)
    assert not bad, bad


def test_the_check_sees_relative_imports():
    """The resolver is right on a relative import (else the test above could not fail)."""
    probe = PACKAGE / "nodes" / "optimiser_node.py"
    assert "flexrbo_ros.nodes.server_pool" in _imports(probe)
