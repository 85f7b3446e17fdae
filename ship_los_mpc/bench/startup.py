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
Benchmark ``startup``: what each node process does before its first callback.

For each node, ``repeats`` fresh processes (run one after another, nodes interleaved)
measure: the import of the node's module (wall and CPU time, modules loaded, whether scipy,
matplotlib or casadi came with it), ``rclpy.init`` and the construction of the node from
the paper's parameter file (parameters declared and validated, publishers, subscriptions).
Discovery and the first message are a property of the graph: ``bench graph`` prints the
whole run against its loop, the difference being start-up and shutdown.
"""

from __future__ import annotations

import json
import os
import statistics
import subprocess
import sys
from typing import Callable, Sequence

from ship_los_mpc.bench.common import config_file, ms, table

#: Node modules and their node classes.
NODES = {
    'vessel_simulator': 'VesselSimulatorNode',
    'los_guidance': 'LosGuidanceNode',
    'mpc_controller': 'MpcControllerNode',
    'mcap_recorder': 'McapRecorder',
}

_PROBE = r"""
import json, os, resource, sys, time, tempfile
def cpu():
    usage = resource.getrusage(resource.RUSAGE_SELF)
    return usage.ru_utime + usage.ru_stime
name, cls, params = sys.argv[1:4]
w0, c0 = time.perf_counter(), cpu()
module = __import__('ship_los_mpc.nodes.' + name, fromlist=[cls])
w1, c1 = time.perf_counter(), cpu()
heavy = sorted({m.split('.')[0] for m in sys.modules} & {'scipy', 'matplotlib', 'casadi'})
count = len(sys.modules)
import rclpy
rclpy.init(args=['--ros-args', '--params-file', params])
w2, c2 = time.perf_counter(), cpu()
kwargs = {}
if name == 'mcap_recorder':
    from rclpy.parameter import Parameter
    kwargs['parameter_overrides'] = [Parameter('output', value=os.path.join(
        tempfile.mkdtemp(), 'x.mcap'))]
node = getattr(module, cls)(**kwargs)
w3, c3 = time.perf_counter(), cpu()
node.destroy_node()
rclpy.try_shutdown()
print(json.dumps({'import_wall': w1 - w0, 'import_cpu': c1 - c0, 'modules': count,
                  'heavy': heavy, 'init_wall': w2 - w1, 'node_wall': w3 - w2,
                  'node_cpu': c3 - c2}))
"""


def probe(name: str, params: str) -> dict:
    """Return the start-up figures of one fresh process of node ``name``."""
    env = dict(os.environ)
    env.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    done = subprocess.run([sys.executable, '-c', _PROBE, name, NODES[name], params],
                          capture_output=True, text=True, env=env, timeout=120)
    lines = [line for line in done.stdout.splitlines() if line.startswith('{')]
    if done.returncode != 0 or not lines:
        raise RuntimeError(f'{name}: start-up probe failed: {done.stderr[-2000:]}')
    return json.loads(lines[-1])


def bench_startup(out: Callable[[str], None] = print, nodes: Sequence[str] = tuple(NODES),
                  repeats: int = 5, params: str = 'paper_fixed_los.yaml') -> bool:
    """
    Print the start-up of each node process (median of ``repeats``); return True.

    Parameters
    ----------
    out : callable
        Receives the printed lines.
    nodes : sequence of str
        Keys of :data:`NODES`.
    repeats : int
        Fresh processes per node (interleaved across the nodes).
    params : str
        Parameter file in ``config/`` the nodes are constructed from.

    """
    path = str(config_file(params))
    samples: dict[str, list] = {name: [] for name in nodes}
    for _ in range(repeats):
        for name in nodes:
            samples[name].append(probe(name, path))
    rows = []
    for name in nodes:
        runs = samples[name]

        def median(key: str, runs=runs) -> float:
            return statistics.median(run[key] for run in runs)
        rows.append((name, ms(median('import_wall')), ms(median('import_cpu')),
                     int(median('modules')), ', '.join(runs[-1]['heavy']) or 'none',
                     ms(median('init_wall')), ms(median('node_wall')),
                     ms(median('node_cpu'))))
    out(f'\n### Node start-up before discovery ({params}, median of {repeats} fresh '
        'processes each)\n')
    out(table(('node', 'import wall (ms)', 'import CPU (ms)', 'modules loaded',
               'scipy / matplotlib / casadi', 'rclpy.init (ms)', 'node construction (ms)',
               'construction CPU (ms)'), rows))
    return True


__all__ = ['NODES', 'bench_startup', 'probe']
