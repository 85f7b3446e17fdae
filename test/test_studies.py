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
Test the studies: sweep on every engine, resume, a killed worker, refusals, tune, verify.

Engines: an external Dask cluster, a LocalCluster and this process. A killed worker, an
interrupted study, refusal of bad studies, tuning and verification through the node graph.

The oracle of every row is ``simulate`` of the same point; runs are kept short with
``vessel_simulator.time_limit`` so the module stays within about a minute.
"""

import json
import os
from pathlib import Path
import signal
import socket
import subprocess
import sys
import time

from conftest import installed_command
import pytest
from ship_los_mpc.studies.runner import TIMING_COLUMNS
from ship_los_mpc.studies.store import read_journal, read_parquet, rows_equal
from ship_los_mpc.tools.cli import main
import yaml

CONFIG = Path(__file__).resolve().parent.parent / 'config'
BASE = str(CONFIG / 'paper_fixed_los.yaml')
DASK = str(Path(sys.executable).parent / 'dask')
CLI = installed_command('ship-los-mpc')
#: Fixed overrides of the small studies: short runs with measurement noise, so seeds matter.
FIXED = ['vessel_simulator.time_limit=15.0', 'vessel_simulator.noise_position_std=0.05']
SMALL = ['--grid', 'los_guidance.lookahead=3.2,6.4', '--grid', 'mpc_controller.mode=los,non_los',
         '--seeds', '2'] + [arg for item in FIXED for arg in ('--set', item)]


def sweep(out: Path, *extra: str, args=None) -> int:
    """Run ``sweep`` in this process."""
    return main(['sweep', BASE, *(SMALL if args is None else args), '--out', str(out),
                 *extra])


def free_port() -> int:
    with socket.socket() as probe:
        probe.bind(('127.0.0.1', 0))
        return probe.getsockname()[1]


def stop(process: subprocess.Popen) -> None:
    """Stop a process group started by a test: SIGTERM, then SIGKILL."""
    if process.poll() is None:
        os.killpg(process.pid, signal.SIGTERM)
        try:
            process.wait(timeout=10)
        except subprocess.TimeoutExpired:
            os.killpg(process.pid, signal.SIGKILL)
            process.wait()


@pytest.fixture(scope='module')
def cluster(tmp_path_factory):
    """Start a ``dask scheduler`` and two ``dask worker`` processes on 127.0.0.1."""
    from distributed import Client
    folder = tmp_path_factory.mktemp('dask')
    address = f'tcp://127.0.0.1:{free_port()}'
    processes = []

    def start(*command: str, log: str) -> subprocess.Popen:
        stream = open(folder / log, 'w')
        process = subprocess.Popen(command, stdout=stream, stderr=subprocess.STDOUT,
                                   start_new_session=True, cwd=folder)
        processes.append(process)
        return process

    start(DASK, 'scheduler', '--host', '127.0.0.1', '--port', address.rsplit(':', 1)[1],
          '--no-dashboard', log='scheduler.log')
    workers = [start(DASK, 'worker', address, '--host', '127.0.0.1', '--nthreads', '1',
                     '--nworkers', '1', '--no-dashboard', '--local-directory', str(folder),
                     log=f'worker{i}.log') for i in range(2)]
    try:
        with Client(address, timeout='60s') as client:
            client.wait_for_workers(2, timeout=60)
        yield {'address': address, 'workers': workers}
    finally:
        for process in reversed(processes):
            stop(process)


def rows_of(out: Path) -> list[dict]:
    return read_parquet(out / 'results.parquet')


def assert_same(a, b) -> None:
    differences = rows_equal(a, b, ignore=TIMING_COLUMNS)
    assert not differences, '\n'.join(differences[:10])


def simulate_point(row: dict, tmp_path: Path, base: str = BASE, fixed=FIXED) -> dict:
    """Return the metrics.json of ``simulate`` at the row's point."""
    sets = list(fixed)
    for column in ('los_guidance.lookahead', 'mpc_controller.mode',
                   'vessel_simulator.noise_seed'):
        if column in row:
            sets.append(f'{column}={json.dumps(row[column])}')
    out = tmp_path / f'simulate-{row["run"]}'
    main(['simulate', base, '--out', str(out)] + [a for s in sets for a in ('--set', s)])
    return json.loads((out / 'metrics.json').read_text())


def test_rows_identical_on_external_cluster_local_cluster_and_in_process(cluster, tmp_path):
    assert sweep(tmp_path / 'external', '--scheduler', cluster['address']) == 0
    assert sweep(tmp_path / 'local', '--workers', '1') == 0
    assert sweep(tmp_path / 'inprocess', '--workers', '0') == 0
    external = rows_of(tmp_path / 'external')
    assert len(external) == 8 and [r['run'] for r in external] == list(range(8))
    assert {r['status'] for r in external} == {'time limit'}
    assert_same(external, rows_of(tmp_path / 'local'))
    assert_same(external, rows_of(tmp_path / 'inprocess'))
    # Seeds paired across points: two distinct noise seeds, each at every point.
    assert len({r['vessel_simulator.noise_seed'] for r in external}) == 2
    for row in external:
        metrics = simulate_point(row, tmp_path)
        for name, value in metrics.items():
            if name in row and name not in TIMING_COLUMNS:
                assert row[name] == value, (row['run'], name)
    csv_lines = (tmp_path / 'external' / 'results.csv').read_text().splitlines()
    assert len(csv_lines) == 9 and csv_lines[0].startswith('run,key,base,los_guidance.lookahead')
    summary = (tmp_path / 'external' / 'summary.md').read_text()
    assert '| `los_guidance.lookahead` | `mpc_controller.mode` | runs | mean | p5 | p50 | p95 |' \
        in summary
    assert (tmp_path / 'external' / 'figures' / 'los_guidance.lookahead.png').stat().st_size > 0


LONG = ['--grid', 'los_guidance.lookahead=2.4,3.2,4.0,4.8,5.6,6.4', '--grid',
        'mpc_controller.mode=los,non_los', '--set', 'vessel_simulator.time_limit=120.0']


def wait_rows(out: Path, count: int, process: subprocess.Popen, timeout: float = 120.0) -> None:
    deadline = time.monotonic() + timeout
    while len(read_journal(out / 'journal.jsonl')) < count:
        assert process.poll() is None, 'the study ended before the rows were seen'
        assert time.monotonic() < deadline, 'no rows arrived'
        time.sleep(0.02)


def test_killed_worker_study_completes_with_every_row(cluster, tmp_path):
    reference = tmp_path / 'reference'
    assert sweep(reference, '--workers', '0', args=LONG) == 0
    out = tmp_path / 'killed'
    process = subprocess.Popen([*CLI, 'sweep', BASE, *LONG, '--out', str(out), '--scheduler',
                                cluster['address']], stdout=subprocess.PIPE,
                               stderr=subprocess.STDOUT, text=True)
    try:
        wait_rows(out, 1, process)
        victim = cluster['workers'][0]
        os.killpg(victim.pid, signal.SIGKILL)  # the worker and its nanny, mid-study
        victim.wait()
        output, _ = process.communicate(timeout=300)
    finally:
        if process.poll() is None:
            process.kill()
    assert process.returncode == 0, output
    rows = rows_of(out)
    assert len(read_journal(out / 'journal.jsonl')) == 12
    assert_same(rows_of(reference), rows)


def test_interrupted_study_resumes_without_duplicates(tmp_path):
    out = tmp_path / 'study'
    process = subprocess.Popen([*CLI, 'sweep', BASE, *LONG, '--out', str(out), '--workers', '1'],
                               stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    try:
        wait_rows(out, 2, process)
        process.send_signal(signal.SIGINT)
        output, _ = process.communicate(timeout=120)
    finally:
        if process.poll() is None:
            process.kill()
    assert process.returncode == 130, output
    finished = read_journal(out / 'journal.jsonl')
    assert 2 <= len(finished) < 12
    # Every finished row is readable in both tables.
    assert len(rows_of(out)) == len(finished)
    assert len((out / 'results.csv').read_text().splitlines()) == len(finished) + 1
    assert sweep(out, '--workers', '0', args=LONG) == 0
    lines = (out / 'journal.jsonl').read_text().splitlines()
    assert len(lines) == 12  # the second run ran only what was missing
    rows = rows_of(out)
    assert [r['run'] for r in rows] == list(range(12))
    assert len({r['key'] for r in rows}) == 12
    assert sweep(tmp_path / 'fresh', '--workers', '0', args=LONG) == 0
    assert_same(rows_of(tmp_path / 'fresh'), rows)


def test_failed_run_is_recorded_and_the_study_goes_on(tmp_path, monkeypatch):
    from ship_los_mpc.studies import runner
    real = runner.run_offline

    def flaky(scenario):
        if scenario.guidance.lookahead == 6.4:
            raise RuntimeError('solver exploded')
        return real(scenario)

    monkeypatch.setattr(runner, 'run_offline', flaky)
    assert sweep(tmp_path, '--workers', '0') == 1
    rows = rows_of(tmp_path)
    failed = [r for r in rows if r['status'] == 'failed']
    assert len(rows) == 8 and len(failed) == 4
    assert all(r['los_guidance.lookahead'] == 6.4 for r in failed)
    assert all(r['error'] == 'RuntimeError: solver exploded' for r in failed)
    assert all(r['cross_track_rms_m'] is not None for r in rows if r['status'] != 'failed')


def test_seed_and_key_depend_on_the_point_not_on_the_order():
    from ship_los_mpc.studies.points import expand
    from ship_los_mpc.studies.spec import build_study

    def points(grid, paired=True):
        study = build_study({'grid': grid, 'seeds': 2, 'seed': 7, 'paired_seeds': paired},
                            bases=[BASE])
        return {(p.columns['los_guidance.lookahead'], p.columns['seed']): p
                for p in expand(study)}

    small = points({'los_guidance.lookahead': [4.8]})
    large = points({'los_guidance.lookahead': [6.4, 3.2, 4.8]})
    assert set(small) <= set(large)
    for where, point in small.items():
        assert point.key == large[where].key
        assert point.overrides == large[where].overrides
    unpaired = points({'los_guidance.lookahead': [3.2, 4.8]}, paired=False)
    seeds = {lookahead: {s for (la, s) in unpaired if la == lookahead} for lookahead in (3.2, 4.8)}
    assert seeds[3.2].isdisjoint(seeds[4.8])


@pytest.mark.parametrize('args, named', [
    (['--grid', 'los_guidance.lookahed=1,2'], 'los_guidance.lookahed'),
    (['--grid', 'los_guidance.lookahead=-1,2'], 'los_guidance.lookahead'),
    (['--grid', 'mpc_controller.horizon='], 'mpc_controller.horizon'),
    (['--grid', 'mpc_controller.mode=los,fancy'], 'mpc_controller.mode'),
    (['--grid', 'mpc_controller.q[4]=1,2'], 'mpc_controller.q[4]'),
    (['--grid', 'vessel_simulator.control_period=0.1,0.2'], 'vessel_simulator.control_period'),
    (['--random', 'vessel_simulator.current_speed=0:9', '--samples', '2'],
     'vessel_simulator.current_speed'),
    (['--random', 'vessel_simulator.current_speed=0:0.1'], 'samples'),
    (['--grid', 'vessel_simulator.current_variation=0.5', '--set',
      'vessel_simulator.current_speed=0.1'], 'vessel_simulator.current_variation'),
    (['--study', '{study}'], 'gird'),
    (['--study', '{study_item}'], 'mpc_controller.horizn'),
])
def test_bad_study_is_refused_before_any_run(tmp_path, capsys, args, named):
    (tmp_path / 'bad.yaml').write_text('gird: {}\n')
    (tmp_path / 'bad_item.yaml').write_text(yaml.safe_dump(
        {'grid': {'mpc_controller.horizn': [5, 10]}}))
    args = [a.format(study=tmp_path / 'bad.yaml', study_item=tmp_path / 'bad_item.yaml')
            for a in args]
    out = tmp_path / 'out'
    assert main(['sweep', BASE, *args, '--out', str(out)]) == 2
    assert named in capsys.readouterr().err
    assert not out.exists()


def test_shipped_studies_are_valid():
    from ship_los_mpc.studies.points import expand
    from ship_los_mpc.studies.spec import build_study, read_study_file
    from ship_los_mpc.studies.tune import build_tune
    folder = CONFIG / 'studies'
    studies = sorted(folder.glob('*.yaml'))
    assert studies
    for path in studies:
        document = read_study_file(path) if 'parameters' not in yaml.safe_load(
            path.read_text()) else None
        if document is None:
            build_tune(path)
        else:
            assert expand(build_study(document, study_path=path))


TUNE = {
    'name': 'tiny', 'base': BASE,
    'set': {'vessel_simulator.time_limit': 15.0, 'vessel_simulator.noise_position_std': 0.05},
    'parameters': {'mpc_controller.r': {'low': 0.02, 'high': 1.0, 'log': True},
                   'mpc_controller.q[0]': {'low': 0.5, 'high': 2.0},
                   'mpc_controller.horizon': {'low': 5, 'high': 15}},
    'conditions': {'grid': {'vessel_simulator.current_speed': [0.0, 0.02]}, 'seeds': 1},
    'objective': {'minimize': {'cross_track_rms_m': 1.0, 'rudder_total_variation_rad': 0.1}},
    'constraints': {'overshoot_max_m': {'max': 2.0}},
    'require_complete': False, 'trials': 3, 'parallel': 2, 'seed': 3,
}


def test_tune_writes_a_best_yaml_that_reproduces_its_objective(tmp_path):
    tune_file = tmp_path / 'tune.yaml'
    tune_file.write_text(yaml.safe_dump(TUNE))
    out = tmp_path / 'tune'
    assert main(['tune', str(tune_file), '--out', str(out), '--workers', '0']) == 0
    trials = read_parquet(out / 'trials.parquet')
    assert len(trials) == 3 and all(t['state'] == 'complete' for t in trials)
    best = min(trials, key=lambda t: t['objective'])
    document = yaml.safe_load((out / 'best.yaml').read_text())
    assert document['mpc_controller']['ros__parameters']['r'] == best['mpc_controller.r']
    assert document['mpc_controller']['ros__parameters']['q'][0] == best['mpc_controller.q[0]']
    conditions = yaml.safe_load((out / 'conditions.yaml').read_text())
    assert len(conditions) == 2
    totals = {'cross_track_rms_m': [], 'rudder_total_variation_rad': []}
    for condition in conditions:
        sets = [f'{k}={json.dumps(v)}' for k, v in condition['overrides'].items()]
        run = tmp_path / f'check-{condition["condition"]}'
        main(['simulate', str(out / 'best.yaml'), '--out', str(run)] +
             [a for s in sets for a in ('--set', s)])
        metrics = json.loads((run / 'metrics.json').read_text())
        for name in totals:
            totals[name].append(metrics[name])
    mean = {name: sum(values) / len(values) for name, values in totals.items()}
    objective = mean['cross_track_rms_m'] + 0.1 * mean['rudder_total_variation_rad']
    assert objective == pytest.approx(best['objective'], rel=1e-12, abs=1e-12)
    # Resuming a finished tuning adds no trial.
    assert main(['tune', str(tune_file), '--out', str(out), '--workers', '0']) == 0
    assert len(read_parquet(out / 'trials.parquet')) == 3


@pytest.mark.parametrize('change, named', [
    ({'parameters': {'mpc_controller.r': {'low': 0.0, 'high': 1.0}}}, 'mpc_controller.r'),
    ({'parameters': {'los_guidance.lookahead': {'low': 1.0, 'high': 1e9}}},
     'los_guidance.lookahead'),
    ({'objective': {'minimize': {'cross_track_rms': 1.0}}}, 'cross_track_rms'),
    ({'constraints': {'overshoot_max_m': {'below': 1}}}, 'constraints.overshoot_max_m'),
])
def test_bad_tune_file_is_refused(tmp_path, capsys, change, named):
    tune_file = tmp_path / 'tune.yaml'
    tune_file.write_text(yaml.safe_dump({**TUNE, **change}))
    assert main(['tune', str(tune_file), '--out', str(tmp_path / 'out')]) == 2
    assert named in capsys.readouterr().err
    assert not (tmp_path / 'out').exists()


@pytest.mark.ros
def test_verify_reruns_rows_through_the_node_graph(tmp_path, ros_domain):
    args = ['--grid', 'los_guidance.lookahead=3.2,6.4', '--set',
            'vessel_simulator.time_limit=10.0']
    assert sweep(tmp_path, '--workers', '0', '--verify', '1', args=args) == 0
    report = (tmp_path / 'verify.md').read_text()
    largest = float(report.rsplit('Largest difference over 1 run(s): ', 1)[1].rstrip('.\n'))
    assert largest < 1e-9
