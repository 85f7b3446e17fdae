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
Benchmarks of ``ship-los-mpc bench``: figures printed, not timed tests.

Each benchmark runs its contenders in this process, one after another, on identical
inputs, checks that they agree and prints Markdown tables (p50/p99 and ratios); the
figures and the command that made them are recorded in BENCHMARKS.md.

=========  ===============================================================================
name       what it measures
=========  ===============================================================================
mpc        the MPC step on the paper route (los, variable_los) against rebuilding the QP,
           cvxpy and condensed dense active-set solvers (:mod:`.mpc_step`)
horizon    the step for N = 10 .. 200: sparse (LosMpc) against condensed (daqp)
offline    the offline run of the paper's scenarios, wall time per simulated second
nmpc       the nonlinear-MPC yardstick (CasADi: IPOPT, SQP): step time against LosMpc and
           the closed loop on the four paper scenarios (:mod:`.nmpc`)
graph      the node graph in lockstep: wall time, real-time factor, identity with the
           offline run, where the CPU time goes (:mod:`.graph_runs`)
latency    realtime mode: odometry message to rudder command, p50/p99
recorder   the MCAP recorder at 100 Hz odometry and under a rising message rate
startup    each node process before its first callback: imports (heavy modules named),
           rclpy.init, node construction (:mod:`.startup`)
size       cost against size: guidance step on routes of 4 .. 100,000 waypoints, the
           recorder's bytes and memory over a simulated hour (:mod:`.size`)
sweep      the study engine: runs per second on Dask (1 and 2 workers) against a plain
           loop over the same runs (:mod:`.sweep`)
foxglove   the live bridge at 100 Hz odometry: DDS reception to client, p50/p99; its CPU
           (:mod:`.foxglove_live`)
=========  ===============================================================================
"""

from __future__ import annotations

import sys
from typing import Callable

from ship_los_mpc.bench.common import machine_info

#: Benchmarks in the order ``bench`` runs them: name -> (module, function).
BENCHMARKS = {
    'mpc': ('ship_los_mpc.bench.mpc_step', 'bench_mpc'),
    'horizon': ('ship_los_mpc.bench.mpc_step', 'bench_horizon'),
    'offline': ('ship_los_mpc.bench.offline', 'bench_offline'),
    'nmpc': ('ship_los_mpc.bench.nmpc', 'bench_nmpc'),
    'graph': ('ship_los_mpc.bench.graph_runs', 'bench_graph'),
    'latency': ('ship_los_mpc.bench.graph_runs', 'bench_latency'),
    'recorder': ('ship_los_mpc.bench.graph_runs', 'bench_recorder'),
    'size': ('ship_los_mpc.bench.size', 'bench_size'),
    'startup': ('ship_los_mpc.bench.startup', 'bench_startup'),
    'sweep': ('ship_los_mpc.bench.sweep', 'bench_sweep'),
    'foxglove': ('ship_los_mpc.bench.foxglove_live', 'bench_foxglove'),
}


def benchmark(name: str) -> Callable[..., bool]:
    """Return the function of benchmark ``name`` (imported on demand)."""
    import importlib
    module, function = BENCHMARKS[name]
    return getattr(importlib.import_module(module), function)


def main(which: list[str]) -> int:
    """
    Run the named benchmarks (all when empty) and print their figures.

    Parameters
    ----------
    which : list of str
        Names from :data:`BENCHMARKS`.

    Returns
    -------
    int
        0 when every benchmark ran and its contenders agreed, 1 when some disagreed,
        2 for an unknown name.

    """
    names = list(which) or list(BENCHMARKS)
    unknown = [name for name in names if name not in BENCHMARKS]
    if unknown:
        print(f'unknown benchmark(s) {", ".join(unknown)}; choose from '
              f'{", ".join(BENCHMARKS)}', file=sys.stderr)
        return 2
    print('## Machine\n')
    for key, value in machine_info().items():
        print(f'- {key}: {value}')
    failed = []
    for name in names:
        if not benchmark(name)(out=lambda line: print(line, flush=True)):
            failed.append(name)
    print(f'\nbenchmarks run: {", ".join(names)}; contenders disagree in: '
          f'{", ".join(failed) or "none"}')
    return 1 if failed else 0


__all__ = ['BENCHMARKS', 'benchmark', 'main']
