# Copyright 2026 ship_los_mpc maintainers
#
# Licensed under the Apache License, Version 2.0 (the "License");
# you may not use this file except in compliance with the License.
# You may obtain a copy of the License at
#
#     http://www.apache.org/licenses/LICENSE-2.0
#
# Unless required by applicable law or agreed to in writing, software
# distributed under the License is distributed on an "AS IS" BASIS,
# WITHOUT WARRANTIES OR CONDITIONS OF ANY KIND, either express or implied.
# See the License for the specific language governing permissions and
# limitations under the License.

"""
List, get, describe and set node parameters through the parameter services.

``ros2 param`` (ros2cli) is not on PyPI; this does what it does through the same services
(rcl_interfaces ListParameters, GetParameters, DescribeParameters, SetParameters), so live
tuning works in the plain Python environment too. Unlike ``ros2 param set`` it exits non-zero
when the node rejects the value.
"""

from __future__ import annotations

import sys
from typing import Optional, Sequence

from ship_los_mpc.contract import EXIT_REJECTED, EXIT_UNREACHABLE
import yaml


def parse_value(text: str):
    """Parse a command-line value the way ``ros2 param set`` does (as YAML)."""
    value = yaml.safe_load(text)
    return list(value) if isinstance(value, tuple) else value


def _value_text(value) -> str:
    from rclpy.parameter import parameter_value_to_python
    return repr(parameter_value_to_python(value))


def run(command: str, node_name: str, name: Optional[str] = None, value: Optional[str] = None,
        timeout: float = 5.0) -> int:
    """
    Run one parameter command against node ``node_name``; print the answer.

    Parameters
    ----------
    command : str
        ``list``, ``get``, ``describe`` or ``set``.
    node_name : str
        Target node, for example ``mpc_controller`` or ``/mpc_controller``.
    name : str, optional
        Parameter name (get, describe, set).
    value : str, optional
        New value as YAML text (set).
    timeout : float
        Wall-clock wait for the services and the answer, s.

    Returns
    -------
    int
        0 on success, 1 if the node rejected the value, 3 if it could not be reached.

    """
    import rclpy
    from rclpy.parameter import Parameter
    from rclpy.parameter_client import AsyncParameterClient

    rclpy.init(args=None)
    node = rclpy.create_node('ship_los_mpc_param_tool', start_parameter_services=False)
    try:
        client = AsyncParameterClient(node, node_name)
        if not client.wait_for_services(timeout_sec=timeout):
            print(f'node {node_name} not found (its parameter services do not answer)',
                  file=sys.stderr)
            return EXIT_UNREACHABLE

        def answer(future):
            rclpy.spin_until_future_complete(node, future, timeout_sec=timeout)
            if not future.done():
                raise TimeoutError(f'{node_name} did not answer within {timeout} s')
            return future.result()

        if command == 'list':
            for parameter in sorted(answer(client.list_parameters()).result.names):
                print(parameter)
        elif command == 'get':
            print(_value_text(answer(client.get_parameters([name])).values[0]))
        elif command == 'describe':
            descriptor = answer(client.describe_parameters([name])).descriptors[0]
            print(f'{descriptor.name}: {descriptor.description}')
            for r in descriptor.floating_point_range:
                print(f'  range [{r.from_value}, {r.to_value}]')
            for r in descriptor.integer_range:
                print(f'  range [{r.from_value}, {r.to_value}]')
            if descriptor.additional_constraints:
                print(f'  constraints: {descriptor.additional_constraints}')
            print(f'  read only: {descriptor.read_only}')
        elif command == 'set':
            result = answer(client.set_parameters(
                [Parameter(name, value=parse_value(value))])).results[0]
            if not result.successful:
                print(f'rejected: {result.reason}', file=sys.stderr)
                return EXIT_REJECTED
            print('set')
        else:
            raise ValueError(f'unknown command {command!r}')
        return 0
    except TimeoutError as error:
        print(error, file=sys.stderr)
        return EXIT_UNREACHABLE
    finally:
        node.destroy_node()
        rclpy.try_shutdown()


def main(argv: Optional[Sequence[str]] = None) -> int:
    """Parse ``ship-los-mpc param COMMAND NODE [NAME [VALUE]]`` arguments and run them."""
    import argparse
    parser = argparse.ArgumentParser(prog='ship-los-mpc param', description=__doc__)
    parser.add_argument('command', choices=('list', 'get', 'describe', 'set'))
    parser.add_argument('node')
    parser.add_argument('name', nargs='?')
    parser.add_argument('value', nargs='?')
    parser.add_argument('--timeout', type=float, default=5.0)
    args = parser.parse_args(argv)
    if args.command != 'list' and args.name is None:
        parser.error(f'{args.command} needs a parameter name')
    if args.command == 'set' and args.value is None:
        parser.error('set needs a value')
    from ship_los_mpc.nodes.common import ensure_environment
    ensure_environment()
    return run(args.command, args.node, args.name, args.value, args.timeout)
