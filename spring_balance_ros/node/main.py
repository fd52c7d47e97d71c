"""``spring_balance_node``: run the spring balance node until Ctrl-C or shutdown.

::

    ros2 run spring_balance_ros spring_balance_node --ros-args -p config_file:=arm.yaml
    spring_balance_node --ros-args -p config_file:=arm.yaml      # a venv without ros2
    spring_balance_node --executor single --ros-args ...          # rclpy's SingleThreadedExecutor
    spring_balance_node --executor events --ros-args ...          # EventsExecutor

The default executor is ``LeanExecutor`` (``--executor lean``, see
``spring_balance_ros.node.executors``).

Exits 0 on Ctrl-C or an external shutdown, 2 with a one-line reason on stderr when the config,
the robot description or a parameter cannot be used (or on a bad option).
"""

from __future__ import annotations

import argparse
import sys
from typing import Sequence

import rclpy
from rclpy.exceptions import ParameterException
from rclpy.executors import ExternalShutdownException
from rclpy.utilities import remove_ros_args

from spring_balance_ros.core import SpringBalanceError
from spring_balance_ros.node.executors import (
    DEFAULT_EXECUTOR, EXECUTORS, make_executor, runs_coroutine_callbacks, spin_until_shutdown)
from spring_balance_ros.node.node import SpringBalanceNode

EXIT_OK = 0
EXIT_BAD_INPUT = 2


def _parse_options(argv: Sequence[str]) -> argparse.Namespace:
    parser = argparse.ArgumentParser(
        prog='spring_balance_node',
        description='The spring balance node (ROS arguments go after --ros-args).')
    parser.add_argument('--executor', choices=EXECUTORS, default=DEFAULT_EXECUTOR,
                        help=f'rclpy executor (default: {DEFAULT_EXECUTOR})')
    return parser.parse_args(list(argv))


def main(args: Sequence[str] | None = None) -> int:
    """Initialise rclpy, spin the node, clean up; return the exit status.

    Parameters
    ----------
    args
        Command line including ``--ros-args ...`` (default: ``sys.argv``).
    """
    argv = list(sys.argv if args is None else args)
    try:
        options = _parse_options(remove_ros_args(argv)[1:])
    except SystemExit as err:
        return int(err.code or 0)
    rclpy.init(args=argv)
    context = rclpy.get_default_context()
    node = None
    executor = make_executor(options.executor, context=context)
    try:
        node = SpringBalanceNode(context=context,
                                 coroutine_services=runs_coroutine_callbacks(executor))
        executor.add_node(node)
        spin_until_shutdown(executor, context)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except (SpringBalanceError, ParameterException) as err:
        print(f'spring_balance_node: error: {err}', file=sys.stderr)
        return EXIT_BAD_INPUT
    finally:
        executor.shutdown()
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
    return EXIT_OK


if __name__ == '__main__':
    sys.exit(main())
