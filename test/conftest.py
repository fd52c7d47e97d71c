"""Shared fixtures: the shipped configs, small URDFs written for the tests, the node's graph."""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any, Iterator

import pytest

from spring_balance_ros.core import load_config

REPO = Path(__file__).resolve().parent.parent
CONFIG_DIR = REPO / 'config'
#: The ROS domain of every node test (in-process graphs and the node processes they start):
#: ROS_DOMAIN_ID when set, so that tests running beside other ROS work pick their own.
NODE_TEST_DOMAIN_ID = int(os.environ.get('ROS_DOMAIN_ID') or 61)


def link_xml(name: str, mass: float, com: tuple[float, float, float]) -> str:
    """A URDF link with a point-like inertia at ``com``."""
    x, y, z = com
    return (f'<link name="{name}"><inertial><origin xyz="{x} {y} {z}"/><mass value="{mass}"/>'
            f'<inertia ixx="0.01" ixy="0" ixz="0" iyy="0.02" iyz="0" izz="0.03"/></inertial>'
            f'</link>')


def joint_xml(name: str, parent: str, child: str, *, kind: str = 'revolute',
              origin: tuple[float, float, float] = (0, 0, 0),
              axis: tuple[float, float, float] = (0, -1, 0), extra: str = '') -> str:
    """A URDF joint; revolute and prismatic ones get generous limits."""
    limit = ('' if kind in ('fixed', 'continuous')
             else '<limit lower="-3" upper="3" effort="100" velocity="1"/>')
    return (f'<joint name="{name}" type="{kind}"><parent link="{parent}"/>'
            f'<child link="{child}"/><origin xyz="{origin[0]} {origin[1]} {origin[2]}"/>'
            f'<axis xyz="{axis[0]} {axis[1]} {axis[2]}"/>{limit}{extra}</joint>')


def robot_xml(*parts: str, name: str = 'test_robot') -> str:
    return f'<?xml version="1.0"?><robot name="{name}">{"".join(parts)}</robot>'


@pytest.fixture(scope='session')
def default_config():
    return load_config(CONFIG_DIR / 'default.yaml')


@pytest.fixture(scope='session')
def default_model(default_config):
    return default_config.build_model()


@pytest.fixture(scope='session')
def arm7_config():
    return load_config(CONFIG_DIR / 'arm7.yaml')


@pytest.fixture(scope='session')
def arm7_model(arm7_config):
    return arm7_config.build_model()


# -- the node on an in-process rclpy graph ------------------------------------------------------


@pytest.fixture(params=['lean', 'single'])
def graph(request: pytest.FixtureRequest) -> Iterator[Any]:
    """A ``LocalGraph``: own context, localhost discovery, ``NODE_TEST_DOMAIN_ID``.

    Every node test runs on ``spring_balance_node``'s default executor (``LeanExecutor``, with
    its fast path for joint_states) and on rclpy's ``SingleThreadedExecutor``.
    """
    from spring_balance_ros.node.graph import LocalGraph  # rclpy only for the node tests
    local_graph = LocalGraph(NODE_TEST_DOMAIN_ID, executor=request.param, force_localhost=True)
    try:
        yield local_graph
    finally:
        local_graph.close()


def start_node(graph: Any, parameters: dict[str, Any] | None = None) -> Any:
    """A ``SpringBalanceNode`` with parameter overrides, spun by ``graph``."""
    from rclpy.parameter import Parameter

    from spring_balance_ros.node.node import SpringBalanceNode
    overrides = [Parameter(name, value=value) for name, value in (parameters or {}).items()]
    return graph.add(SpringBalanceNode(context=graph.context, parameter_overrides=overrides))


@pytest.fixture
def cli(capsys):
    """Run the ``spring_balance`` command line in-process; return (code, stdout, stderr)."""
    from spring_balance_ros.cli import main

    def run(*argv: str) -> tuple[int, str, str]:
        code = main.main(list(argv))
        captured = capsys.readouterr()
        return code, captured.out, captured.err
    return run
