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
``sweep --verify K``: rerun K rows through the full node graph and compare.

K rows are drawn (seeded by the study seed) among the rows that did not fail. Each is
written as a parameter file (``DIR/verify/run-<id>/params.yaml``) and run by the graph runner
in a process of its own, in a ROS domain of its own (localhost discovery); the metrics of
its ``metrics.json`` are compared with the offline row. The largest absolute difference over
all metrics (the wall-clock ones aside) is reported and written to ``DIR/verify.md``.
"""

from __future__ import annotations

import json
import math
import os
from pathlib import Path
import subprocess
import sys
from typing import Any, Callable, Sequence

import numpy as np

from ship_los_mpc.studies.paramsfile import write_parameter_file
from ship_los_mpc.studies.points import Point
from ship_los_mpc.studies.runner import COMPLETE, FAILED, metric_names, TIMING_COLUMNS
from ship_los_mpc.studies.spec import Study

#: ROS domains used by verification runs (apart from the tests' 1..100).
DOMAIN_FIRST = 101
DOMAIN_COUNT = 100
#: Wall-clock limit of one graph run, s.
GRAPH_TIMEOUT = 900.0


def metric_difference(a: Any, b: Any) -> float:
    """Return the largest absolute difference of two metric values (inf if incomparable)."""
    if a is None and b is None:
        return 0.0
    if isinstance(a, list) and isinstance(b, list):
        if len(a) != len(b):
            return math.inf
        return max((metric_difference(x, y) for x, y in zip(a, b)), default=0.0)
    if isinstance(a, (int, float)) and isinstance(b, (int, float)):
        if math.isnan(a) and math.isnan(b):
            return 0.0
        return abs(float(a) - float(b))
    return 0.0 if a == b else math.inf


def domain_for(index: int) -> int:
    """Return the ROS domain of verification run ``index``."""
    return DOMAIN_FIRST + (os.getpid() + 37 * index) % DOMAIN_COUNT


def graph_command(params: Path, out: Path) -> list[str]:
    """Return the command that runs the node graph of ``params`` into ``out``."""
    from ship_los_mpc.runner.graph import run_graph
    return [sys.executable, '-m', run_graph.__module__, str(params), '--out', str(out)]


def verify_rows(study: Study, points: Sequence[Point], rows: Sequence[dict], count: int,
                out: Path, log: Callable[[str], None] = print) -> float:
    """
    Rerun ``count`` random rows through the node graph; return the largest difference.

    Returns
    -------
    float
        Largest absolute difference between a graph metric and the offline row's (inf when
        a graph run failed or disagreed on completing the route).

    """
    candidates = [row for row in rows if row['status'] != FAILED]
    rng = np.random.default_rng([study.seed, 0x5e1f])
    chosen = sorted(rng.choice(len(candidates), size=min(count, len(candidates)),
                               replace=False).tolist()) if candidates else []
    by_run = {point.run: point for point in points}
    bases = {path.stem: path for path in study.bases}
    names = [m for m in metric_names() if m not in TIMING_COLUMNS]
    lines = ['# Verification through the node graph', '',
             '| run | domain | graph exit | largest difference | metric |',
             '|---|---|---|---|---|']
    largest = 0.0
    for index, position in enumerate(chosen):
        row = candidates[position]
        point = by_run[row['run']]
        folder = out / 'verify' / f'run-{row["run"]}'
        params = write_parameter_file(bases[point.base], point.overrides,
                                      folder / 'params.yaml',
                                      comment=f'run {row["run"]} of study {study.name}')
        domain = domain_for(index)
        env = dict(os.environ, ROS_DOMAIN_ID=str(domain))
        env.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
        log(f'verify: run {row["run"]} through the node graph (ROS domain {domain})')
        with open(folder / 'graph.log', 'w') as stream:
            code = subprocess.run(graph_command(params, folder), env=env, stdout=stream,
                                  stderr=subprocess.STDOUT, timeout=GRAPH_TIMEOUT).returncode
        metrics_path = folder / 'metrics.json'
        worst, where = math.inf, 'graph run failed'
        if metrics_path.is_file():
            graph = json.loads(metrics_path.read_text())
            graph_complete = bool(graph.get('finished'))
            if graph_complete != (row['status'] == COMPLETE):
                where = 'route completion differs'
            else:
                differences = {m: metric_difference(graph.get(m), row.get(m)) for m in names}
                where = max(differences, key=differences.get)
                worst = differences[where]
        largest = max(largest, worst)
        lines.append(f'| {row["run"]} | {domain} | {code} | {worst:.3g} | {where} |')
        log(f'verify: run {row["run"]}: largest difference {worst:.3g} ({where})')
    lines += ['', f'Largest difference over {len(chosen)} run(s): {largest:.3g}.', '']
    (out / 'verify.md').write_text('\n'.join(lines))
    log(f'verify: largest difference between graph and offline rows over {len(chosen)} '
        f'run(s): {largest:.3g} (see {out / "verify.md"})')
    return largest
