"""``~/retune`` and ``auto_retune`` on a real in-process rclpy graph (issue 4, item 7).

The oracle of a successful re-tune is the core: the published residual must equal the core's
evaluation of the springs that ``design.retune`` finds for the same payload (1e-9), be about
zero, and the attachments must be republished as those springs.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest
from rclpy.parameter import Parameter
from sensor_msgs.msg import JointState
from std_msgs.msg import String
from std_srvs.srv import Trigger
import yaml

from conftest import NODE_TEST_DOMAIN_ID, start_node
from spring_balance_ros.core import load_config, Payload, springs_to_yaml
from spring_balance_ros.design.retune import retune
from spring_balance_ros.node.executors import runs_coroutine_callbacks
from spring_balance_ros.node.graph import Echo, joint_state_message, LocalGraph
from spring_balance_ros.node.node import default_config_path, LATCHED_QOS, SpringBalanceNode

TOLERANCE = 1e-9
BALANCED = 1e-6  # N m: the re-tuned residual at any configuration
JOINTS = ('joint1', 'joint2', 'joint3')
CONFIGURATIONS = (np.array([0.3, -0.6, 0.9]), np.array([1.4, 0.8, -1.2]),
                  np.array([-0.2, 1.9, 0.4]))
PAYLOAD_COM = (0.15, 0.0, 0.0)


@pytest.fixture(scope='module')
def config() -> Any:
    return load_config(default_config_path())


class RetuneRig:
    """The node, a joint_states publisher, echoes of the residual and attachments, a client."""

    def __init__(self, graph: LocalGraph, parameters: dict[str, Any] | None = None,
                 node: SpringBalanceNode | None = None) -> None:
        self.graph = graph
        self.node = node or start_node(graph, parameters)
        self.residual: Echo[JointState] = graph.echo(JointState,
                                                     '/spring_balance/residual_torque')
        self.attachments: Echo[String] = graph.echo(String, '/spring_balance/attachments',
                                                    LATCHED_QOS)
        self.publisher = graph.helper.create_publisher(JointState, 'joint_states', 10)
        self.client = graph.helper.create_client(Trigger, '/spring_balance/retune')
        assert graph.spin_until(lambda: self.publisher.get_subscription_count() > 0
                                and self.client.service_is_ready()
                                and self.attachments.last is not None)

    def residual_at(self, q: np.ndarray) -> np.ndarray:
        count = len(self.residual.messages)
        self.publisher.publish(joint_state_message(JOINTS, q))
        assert self.graph.spin_until(lambda: len(self.residual.messages) > count, timeout_s=3.0)
        return np.asarray(self.residual.last.effort)

    def call_retune(self) -> Trigger.Response:
        future = self.client.call_async(Trigger.Request())
        assert self.graph.spin_until(future.done, timeout_s=60.0)
        return future.result()

    def set_payload_mass(self, mass: float) -> None:
        result = self.node.set_parameters([Parameter('payload.mass', value=mass)])[0]
        assert result.successful, result.reason


def leaves(tree: Any, path: str = '') -> dict[str, Any]:
    """Every scalar of a YAML tree by its path (``springs.0.proximal.a``)."""
    if isinstance(tree, dict):
        items = tree.items()
    elif isinstance(tree, list):
        items = enumerate(tree)
    else:
        return {path: tree}
    found: dict[str, Any] = {}
    for key, value in items:
        found.update(leaves(value, f'{path}.{key}' if path else str(key)))
    return found


def assert_same_springs(yaml_text: str, springs: Any) -> None:
    """The published attachments are ``springs`` (numbers to 1e-9 relative)."""
    published = leaves(yaml.safe_load(yaml_text))
    expected = leaves(yaml.safe_load(springs_to_yaml(springs)))
    assert published.keys() == expected.keys()
    for key, value in expected.items():
        if isinstance(value, float):
            assert published[key] == pytest.approx(value, rel=1e-9), key
        else:
            assert published[key] == value, key


def expected_springs(config: Any, mass: float) -> tuple[Any, ...]:
    """What the design code finds for the payload, computed here independently of the node."""
    payload = Payload(config.payload.link, mass, PAYLOAD_COM)
    return retune(config.build_model(), payload, workspace_deg=config.workspace_deg).springs


def test_retune_brings_the_residual_back_to_zero(graph: LocalGraph, config: Any) -> None:
    check_retune_brings_the_residual_back_to_zero(RetuneRig(graph), config)


def test_retune_on_the_events_executor(config: Any) -> None:
    """The EventsExecutor cannot run coroutine services: the node serves ~/retune blocking."""
    with LocalGraph(NODE_TEST_DOMAIN_ID, executor='events', force_localhost=True) as graph:
        assert not runs_coroutine_callbacks(graph.executor)
        node = graph.add(SpringBalanceNode(context=graph.context, coroutine_services=False))
        check_retune_brings_the_residual_back_to_zero(RetuneRig(graph, node=node), config)


def check_retune_brings_the_residual_back_to_zero(rig: RetuneRig, config: Any) -> None:
    mass = 6.0
    rig.set_payload_mass(mass)
    loaded = config.build_model().with_payload(Payload('link4', mass, PAYLOAD_COM))
    for q in CONFIGURATIONS:
        unbalanced = rig.residual_at(q)
        np.testing.assert_allclose(unbalanced, loaded.evaluate(q).residual_torque,
                                   atol=TOLERANCE)
    assert np.max(np.abs(unbalanced)) > 1.0

    response = rig.call_retune()
    assert response.success, response.message
    assert response.message.startswith('re-tuned for payload 6 kg on link4')
    assert 's14.a 0.1 -> ' in response.message and 'Max |residual|' in response.message

    springs = expected_springs(config, mass)
    retuned = loaded.with_springs(springs)
    for q in CONFIGURATIONS:
        residual = rig.residual_at(q)
        np.testing.assert_allclose(residual, retuned.evaluate(q).residual_torque,
                                   atol=TOLERANCE)
        assert np.max(np.abs(residual)) < BALANCED
    assert rig.graph.spin_until(lambda: len(rig.attachments.messages) == 2)
    assert_same_springs(rig.attachments.last.data, springs)
    assert rig.node.publish_diagnostics().value('last re-tune').startswith('re-tuned')


def test_joint_states_are_evaluated_while_a_retune_runs(graph: LocalGraph,
                                                        config: Any) -> None:
    """The re-tune awaits its worker thread in its own callback group: outputs go on meanwhile.

    The re-tune solves over thousands of configurations (about 0.1 s or more); one joint state
    is evaluated in well under a millisecond, so its output arrives before the answer.
    """
    rig = RetuneRig(graph)
    rig.set_payload_mass(6.0)
    future = rig.client.call_async(Trigger.Request())
    assert rig.graph.spin_until(lambda: rig.node.retune_running, timeout_s=10.0)
    q = CONFIGURATIONS[1]
    loaded = config.build_model().with_payload(Payload('link4', 6.0, PAYLOAD_COM))
    np.testing.assert_allclose(rig.residual_at(q), loaded.evaluate(q).residual_torque,
                               atol=TOLERANCE)  # the old springs, while the re-tune runs
    assert not future.done()
    assert rig.graph.spin_until(future.done, timeout_s=60.0)
    assert future.result().success, future.result().message


def test_infeasible_retune_leaves_the_springs_unchanged(graph: LocalGraph,
                                                        config: Any) -> None:
    rig = RetuneRig(graph)
    springs_before = rig.node.model.springs
    rig.set_payload_mass(500.0)
    response = rig.call_retune()
    assert not response.success
    assert 'cannot re-tune for the payload' in response.message
    assert 'Springs unchanged.' in response.message
    assert rig.node.model.springs == springs_before
    loaded = config.build_model().with_payload(Payload('link4', 500.0, PAYLOAD_COM))
    q = CONFIGURATIONS[0]
    np.testing.assert_allclose(rig.residual_at(q), loaded.evaluate(q).residual_torque,
                               atol=TOLERANCE)
    rig.graph.spin_for(0.1)
    assert len(rig.attachments.messages) == 1  # not republished
    assert rig.attachments.last.data == springs_to_yaml(config.springs)
    assert rig.node.publish_diagnostics().value('last re-tune').startswith('failed: ')


def test_auto_retune_follows_payload_changes(graph: LocalGraph, config: Any) -> None:
    rig = RetuneRig(graph, {'auto_retune': True})
    for count, mass in enumerate((4.0, 12.0), start=2):
        rig.set_payload_mass(mass)
        assert rig.graph.spin_until(lambda: len(rig.attachments.messages) == count,
                                    timeout_s=60.0)
        springs = expected_springs(config, mass)
        assert_same_springs(rig.attachments.last.data, springs)
        retuned = config.build_model().with_payload(
            Payload('link4', mass, PAYLOAD_COM)).with_springs(springs)
        q = CONFIGURATIONS[1]
        residual = rig.residual_at(q)
        np.testing.assert_allclose(residual, retuned.evaluate(q).residual_torque,
                                   atol=TOLERANCE)
        assert np.max(np.abs(residual)) < BALANCED


def test_failed_auto_retune_is_a_diagnostics_warning(graph: LocalGraph) -> None:
    rig = RetuneRig(graph, {'auto_retune': True})
    springs_before = rig.node.model.springs
    rig.set_payload_mass(500.0)
    assert rig.graph.spin_until(lambda: rig.node.last_retune is not None, timeout_s=60.0)
    assert not rig.node.last_retune.success
    assert rig.node.model.springs == springs_before
    rig.residual_at(CONFIGURATIONS[0])
    report = rig.node.publish_diagnostics()
    assert report.level_name in ('WARN', 'ERROR')
    assert 'auto_retune failed, springs unchanged' in report.message


def test_without_auto_retune_a_payload_change_keeps_the_springs(graph: LocalGraph) -> None:
    rig = RetuneRig(graph)
    springs_before = rig.node.model.springs
    rig.set_payload_mass(4.0)
    rig.residual_at(CONFIGURATIONS[0])
    rig.graph.spin_for(0.2)
    assert rig.node.model.springs == springs_before
    assert len(rig.attachments.messages) == 1
    assert rig.node.last_retune is None
