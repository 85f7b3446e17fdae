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
Benchmark 6: the live bridge ``foxglove_server`` at 100 Hz odometry.

The graph runs in realtime with a control period of 0.01 s (100 Hz odometry, every topic of
the graph published at the step rate), ``foxglove_server`` started by the runner as with
``--foxglove`` but without sim time, so the log time it gives a message is the message's
reception by its DDS subscription (system clock, ns). A Foxglove client
(``test/js/live_client.mjs latency``: @foxglove/ws-protocol over ``ws``, no decoding)
subscribes to every channel and measures, per message, its own reception (system clock)
minus that log time: the latency the bridge adds from DDS reception to the client, through
the bridge's executor, the SDK's queue and the loopback WebSocket. The bridge's CPU time is
read from ``/proc`` over the run, first with the client, then in a second run without one.

Needs node and npm and the pinned packages of ``test/js`` (installed with ``npm ci`` here if
missing).
"""

from __future__ import annotations

import hashlib
import json
from pathlib import Path
import shutil
import socket
import subprocess
import tempfile
from typing import Callable, Optional, Sequence

from ship_los_mpc.bench.common import config_file, ms, Stats, table
from ship_los_mpc.bench.graph_runs import _run_graph, NodeWatcher, write_params
from ship_los_mpc.contract import CLOCK, FOXGLOVE_SERVER, ODOM
from ship_los_mpc.runner.graph import foxglove_node, NodeSpec

#: The npm project of the Foxglove client (the tests' one).
JS_DIR = Path(__file__).resolve().parents[2] / 'test' / 'js'
CLIENT = JS_DIR / 'live_client.mjs'
#: Stamp written by the tests' install of the lock file (see test/conftest.py).
INSTALL_STAMP = JS_DIR / 'node_modules' / '.ship_los_mpc_lock_sha256'


def _node_executable(out: Callable[[str], None]) -> Optional[str]:
    node, npm = shutil.which('node'), shutil.which('npm')
    if node is None or npm is None or not CLIENT.is_file():
        out('\nnode/npm or test/js missing: the bridge benchmark is skipped')
        return None
    wanted = hashlib.sha256((JS_DIR / 'package-lock.json').read_bytes()).hexdigest()
    if not INSTALL_STAMP.is_file() or INSTALL_STAMP.read_text() != wanted:
        subprocess.run([npm, 'ci', '--prefix', str(JS_DIR), '--ignore-scripts', '--no-audit',
                        '--no-fund', '--loglevel=error'], check=True, timeout=600)
        INSTALL_STAMP.write_text(wanted)
    return node


def _free_port() -> int:
    with socket.socket() as probe:
        probe.bind(('127.0.0.1', 0))
        return probe.getsockname()[1]


def cpu_share(samples: Sequence[tuple[float, float]], skip: float = 3.0) -> float:
    """
    Return CPU seconds per wall second after the first ``skip`` s (start-up).

    Parameters
    ----------
    samples : sequence of (float, float)
        (monotonic time, CPU time so far) of one process, s (:class:`NodeWatcher`).
    skip : float
        Wall seconds left out at the start, s.

    """
    if not samples:
        return float('nan')
    window = [(t, cpu) for t, cpu in samples if t >= samples[0][0] + skip]
    if len(window) < 2:
        return float('nan')
    return (window[-1][1] - window[0][1]) / (window[-1][0] - window[0][0])


def _bridge(port: int) -> NodeSpec:
    spec = foxglove_node(port)
    # Without sim time the log time is the DDS reception (system clock): what is measured.
    return NodeSpec(spec.name, sim_time=False, parameters=spec.parameters,
                    ready_topics=spec.ready_topics)


def bench_foxglove(out: Callable[[str], None] = print, params: str = 'paper_fixed_los.yaml',
                   time_limit: float = 30.0, idle_run: bool = True) -> bool:
    """
    Print benchmark 6; return True when the client received every topic.

    Parameters
    ----------
    out : callable
        Receives the printed lines.
    params : str
        Parameter file in ``config/`` (its period is replaced by 0.01 s: 100 Hz odometry).
    time_limit : float
        Simulated (= wall) duration of each run, s.
    idle_run : bool
        Also run the graph with the bridge and no client, for its idle CPU.

    """
    node = _node_executable(out)
    if node is None:
        return True
    period = 0.01
    with tempfile.TemporaryDirectory(prefix='ship_los_mpc_bench_') as tmp:
        folder = Path(tmp)
        path = write_params(config_file(params), folder / params, {
            '/**': {'control_period': period},
            'vessel_simulator': {'time_limit': time_limit, 'real_time_factor': 1.0,
                                 'mode': 'realtime'}})
        port = _free_port()
        client = subprocess.Popen(
            [node, str(CLIENT), f'ws://localhost:{port}', 'latency', '--seconds',
             str(time_limit + 60)], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        with NodeWatcher() as watched:
            code, wall = _run_graph(path, folder / 'watched', realtime=True,
                                    extra_nodes=[_bridge(port)])
        stdout, stderr = client.communicate(timeout=120)
        report = json.loads(stdout) if client.returncode == 0 else {'delays_us': {}}
        idle, idle_code = NodeWatcher(), None
        if idle_run:
            with idle:
                idle_code, _ = _run_graph(path, folder / 'idle', realtime=True,
                                          extra_nodes=[_bridge(_free_port())])
    # A /clock message is logged at its own (simulated) time, not at its reception.
    delays = {topic: series for topic, series in report['delays_us'].items()
              if topic != CLOCK}
    rows = []
    for topic in sorted(delays):
        stats = Stats.of(d * 1e-6 for d in delays[topic])
        rows.append((topic, stats.count, ms(stats.p50), ms(stats.p99), ms(stats.worst)))
    every = Stats.of(d * 1e-6 for series in delays.values() for d in series)
    rows.append(('all topics', every.count, ms(every.p50), ms(every.p99), ms(every.worst)))
    out(f'\n### Live bridge at 100 Hz odometry ({params}, control period {period} s, '
        f'realtime, {time_limit:g} s; one client subscribed to every topic)\n')
    out(table(('topic', 'messages', 'p50 (ms)', 'p99 (ms)', 'worst (ms)'), rows))
    clock_count = len(report['delays_us'].get(CLOCK, []))
    out(f'\n(/clock is left out: it is logged at its own simulated time; {clock_count} '
        'received)')
    busy = cpu_share(watched.cpu.get(FOXGLOVE_SERVER, []))
    quiet = cpu_share(idle.cpu.get(FOXGLOVE_SERVER, []))
    out(f'\nbridge CPU (user + system, after 3 s of start-up): {busy:.1%} of one core with '
        f'the client, {quiet:.1%} without a client; '
        f'{report.get("bytes", 0) / 1e6:.1f} MB to the client; graph exit codes {code}, '
        f'{idle_code}, wall {wall:.1f} s')
    odom_steps = len(report['delays_us'].get(f'/{ODOM}', []))
    out(f'\n{odom_steps} of {int(round(time_limit / period)) + 1} odometry steps reached the '
        'client (it subscribes once /odom is advertised, after the first steps)')
    if client.returncode != 0:
        out(f'\nthe client failed: {stderr.strip()[-500:]}')
    return client.returncode == 0 and f'/{ODOM}' in delays


__all__ = ['bench_foxglove']
