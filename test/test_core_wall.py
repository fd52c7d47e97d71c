"""The core never loads ROS: scripts and notebooks use it without rclpy or message packages."""

from __future__ import annotations

import json
import subprocess
import sys

FORBIDDEN_PREFIXES = ('rclpy', 'sensor_msgs', 'std_msgs', 'std_srvs', 'diagnostic_msgs',
                      'geometry_msgs', 'builtin_interfaces', 'rosidl', 'rosbags')


def loaded_modules(statement: str) -> list[str]:
    script = f'import sys, json\n{statement}\nprint(json.dumps(sorted(sys.modules)))'
    output = subprocess.run([sys.executable, '-c', script], check=True, capture_output=True,
                            text=True).stdout
    return json.loads(output)


def test_import_core_loads_no_ros():
    modules = loaded_modules('import spring_balance_ros.core')
    assert 'spring_balance_ros.core' in modules
    ros = [name for name in modules if name.split('.')[0] in FORBIDDEN_PREFIXES]
    assert ros == []


def test_evaluating_a_config_loads_no_ros():
    modules = loaded_modules(
        'from spring_balance_ros.core import load_config\n'
        'from spring_balance_ros.resources import config_path\n'
        'load_config(config_path()).build_model().evaluate([0.1, 0.2, 0.3])')
    assert [name for name in modules if name.split('.')[0] in FORBIDDEN_PREFIXES] == []


def test_forbidden_detection_works():
    """The check above can fail: importing rclpy is seen."""
    modules = loaded_modules('import rclpy')
    assert 'rclpy' in modules


def test_design_balancers_and_bag_tools_load_no_rclpy():
    """The tools on the core run on a laptop without ROS: only rosbags (pure Python) for bags."""
    modules = loaded_modules(
        'import spring_balance_ros.design.optimise, spring_balance_ros.design.plots\n'
        'import spring_balance_ros.design.retune, spring_balance_ros.design.solve\n'
        'import spring_balance_ros.balancers\n'
        'import spring_balance_ros.bag.parallel, spring_balance_ros.bag.report\n'
        'import spring_balance_ros.bag.simulate')
    allowed_for_bags = ('rosbags',)
    ros = [name for name in modules if name.split('.')[0] in FORBIDDEN_PREFIXES
           and name.split('.')[0] not in allowed_for_bags]
    assert 'spring_balance_ros.bag.analysis' in modules and ros == []
