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
Figures and metrics of one or several recordings, overlaid (``ship-los-mpc report``).

Every number comes from the recorded messages alone (:mod:`ship_los_mpc.recording.log`
turns them into the offline runner's log dict) and every metric from
:func:`ship_los_mpc.core.metrics.compute_metrics`, so a recording of the node graph and
the offline run of the same scenario report the same figures. The plots follow the
paper's Figs. 4-7: trajectory in the horizontal plane with the waypoints and circles of
acceptance (Fig. 6), cross-track error and rudder angle (Figs. 4, 5, 7), heading, and
the LOS parameter l_bar (Fig. 7).
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Sequence

import matplotlib
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
import numpy as np

from ship_los_mpc.core.metrics import compute_metrics
from ship_los_mpc.recording.log import load_recording, RecordedRun
from ship_los_mpc.recording.reader import RecordingReadError

#: Files write_report produces in its output folder.
FIGURES = ('trajectory.png', 'cross_track_error.png', 'heading.png', 'rudder.png',
           'los_parameter.png', 'overview.png')
#: Line styles cycled with the colours so that overlaid runs stay apart in grey print.
LINE_STYLES = ('-', '--', '-.', ':')
#: Columns of metrics.md: (metrics key, header, scale applied to the value).
TABLE_COLUMNS = (
    ('cross_track_rms_m', 'e RMS (m)', 1.0),
    ('cross_track_max_m', '\\|e\\| max (m)', 1.0),
    ('overshoot_initial_m', 'overshoot initial (m)', 1.0),
    ('overshoot_after_switch_m', 'overshoot after switches (m)', 1.0),
    ('settling_time_s', 'settling (s)', 1.0),
    ('rudder_saturated_s', 'rudder saturated (s)', 1.0),
    ('rudder_total_variation_rad', 'rudder total variation (deg)', 180.0 / math.pi),
    ('arrival_time_s', 'arrival (s)', 1.0),
    ('solve_time_p50_ms', 'solve p50 (ms)', 1.0),
    ('solve_time_p99_ms', 'solve p99 (ms)', 1.0),
)
DPI = 120


def _style(index: int) -> dict:
    colour = matplotlib.rcParams['axes.prop_cycle'].by_key()['color']
    return {'color': colour[index % len(colour)],
            'linestyle': LINE_STYLES[index % len(LINE_STYLES)]}


def _deg(values: np.ndarray) -> np.ndarray:
    return np.degrees(np.asarray(values, dtype=float))


def _draw_route(ax, runs: Sequence[RecordedRun]) -> None:
    """Draw each distinct route once: path, waypoints and circles of acceptance."""
    drawn: list[np.ndarray] = []
    for run in runs:
        route = run.waypoints
        if route is None or any(r.shape == route.shape and np.allclose(r, route)
                                for r in drawn):
            continue
        first = not drawn
        drawn.append(route)
        ax.plot(route[:, 1], route[:, 0], color='0.45', linewidth=1.0, linestyle='--',
                zorder=1, label='path' if first else None)
        ax.plot(route[:, 1], route[:, 0], linestyle='none', marker='s', markersize=4,
                color='0.2', zorder=3, label='waypoints' if first else None)
        for k, (north, east) in enumerate(route):
            ax.annotate(f'P{k + 1}', (east, north), textcoords='offset points',
                        xytext=(5, 3), fontsize=8, color='0.2')
    theta = np.linspace(0.0, 2.0 * np.pi, 121)
    labelled = False
    for run in runs:
        for north, east, radius in run.acceptance_circles:
            ax.plot(east + radius * np.sin(theta), north + radius * np.cos(theta),
                    color='0.6', linewidth=0.8, linestyle=':', zorder=1,
                    label=None if labelled else 'circle of acceptance')
            labelled = True


def _plot_trajectory(ax, runs: Sequence[RecordedRun], labels: Sequence[str],
                     equal: bool = True) -> None:
    _draw_route(ax, runs)
    for i, (run, label) in enumerate(zip(runs, labels)):
        log = run.log
        if log['t'].size:
            ax.plot(log['east'], log['north'], label=label, linewidth=1.4, zorder=2,
                    **_style(i))
            ax.plot(log['east'][:1], log['north'][:1], marker='o', markersize=4,
                    color=_style(i)['color'], zorder=4)
    ax.set_xlabel('east (m)')
    ax.set_ylabel('north (m)')
    if equal:
        ax.set_aspect('equal', adjustable='datalim')
    ax.grid(True, linewidth=0.4, alpha=0.6)


def _fit_east(ax, runs: Sequence[RecordedRun]) -> None:
    """Limit the east axis to the tracks and waypoints (not the circles), with a margin."""
    east = [run.log['east'] for run in runs]
    east += [run.waypoints[:, 1] for run in runs if run.waypoints is not None]
    east = np.concatenate(east)
    east = east[np.isfinite(east)]
    if east.size:
        low, high = float(east.min()), float(east.max())
        margin = max(0.5, 0.15 * (high - low))
        ax.set_xlim(low - margin, high + margin)


def _time_axes(ax, ylabel: str) -> None:
    ax.set_xlabel('time (s)')
    ax.set_ylabel(ylabel)
    ax.grid(True, linewidth=0.4, alpha=0.6)


def _plot_cross_track(ax, runs: Sequence[RecordedRun], labels: Sequence[str]) -> None:
    for i, (run, label) in enumerate(zip(runs, labels)):
        ax.plot(run.log['t'], run.log['e'], label=label, **_style(i))
    ax.axhline(0.0, color='0.3', linewidth=0.6)
    _time_axes(ax, 'cross-track error e (m)')


def _plot_rudder(ax, runs: Sequence[RecordedRun], labels: Sequence[str]) -> None:
    limits = []
    for i, (run, label) in enumerate(zip(runs, labels)):
        style = _style(i)
        ax.plot(run.log['t'], _deg(run.log['delta']), label=f'{label}: applied',
                color=style['color'], linestyle='-', linewidth=1.4)
        ax.plot(run.log['t'], _deg(run.log['delta_cmd']), label=f'{label}: commanded',
                color=style['color'], linestyle=':', linewidth=1.0)
        if run.delta_max is not None and math.isfinite(run.delta_max):
            limits.append((run.delta_max, style['color']))
    distinct = {round(limit, 9) for limit, _ in limits}
    for limit, colour in limits:
        # One limit shared by all runs is drawn once in black; different ones per run.
        colour = 'k' if len(distinct) == 1 else colour
        for sign in (1.0, -1.0):
            ax.axhline(sign * math.degrees(limit), color=colour, linestyle='--',
                       linewidth=0.8)
        if len(distinct) == 1:
            break
    if limits:
        ax.plot([], [], color='k', linestyle='--', linewidth=0.8, label='limit')
    _time_axes(ax, 'rudder angle delta (deg)')


def _plot_heading(axes, runs: Sequence[RecordedRun], labels: Sequence[str]) -> None:
    top, bottom = axes
    for i, (run, label) in enumerate(zip(runs, labels)):
        log = run.log
        style = _style(i)
        psi = np.unwrap(log['psi']) if log['psi'].size else log['psi']
        top.plot(log['t'], _deg(psi), label=f'{label}: psi', color=style['color'],
                 linestyle='-')
        psi_ref = run.psi_path + log['psi_bar_ref']
        if psi_ref.size and np.isfinite(psi_ref).any():
            psi_ref = _unwrap_finite(psi_ref)
            top.plot(log['t'], _deg(psi_ref), label=f'{label}: psi_ref (LOS)',
                     color=style['color'], linestyle=':', linewidth=1.0)
        bottom.plot(log['t'], _deg(log['psi_bar']), label=f'{label}: psi_bar',
                    color=style['color'], linestyle='-')
        bottom.plot(log['t'], _deg(log['psi_bar_ref']), label=f'{label}: psi_bar_ref',
                    color=style['color'], linestyle=':', linewidth=1.0)
    _time_axes(top, 'heading psi (deg, from north)')
    _time_axes(bottom, 'relative heading psi_bar (deg)')
    bottom.axhline(0.0, color='0.3', linewidth=0.6)


def _unwrap_finite(angle: np.ndarray) -> np.ndarray:
    out = np.array(angle, dtype=float)
    finite = np.isfinite(out)
    out[finite] = np.unwrap(out[finite])
    return out


def _plot_l_bar(ax, runs: Sequence[RecordedRun], labels: Sequence[str]) -> None:
    for i, (run, label) in enumerate(zip(runs, labels)):
        ax.plot(run.log['t'], run.log['l_bar'], label=label, **_style(i))
    ax.axhline(0.0, color='0.3', linewidth=0.6)
    _time_axes(ax, 'LOS parameter l_bar (1)')


def _legend(ax, **kwargs) -> None:
    handles, _ = ax.get_legend_handles_labels()
    if handles:
        ax.legend(fontsize=8, framealpha=0.85, **kwargs)


def _figure(rows: int = 1, cols: int = 1, **kwargs):
    # A bare Figure on the Agg canvas: no pyplot state, no display, nothing to close.
    fig = Figure(figsize=kwargs.pop('figsize'))
    FigureCanvasAgg(fig)
    return fig, fig.subplots(rows, cols, **kwargs)


def _save(fig, path: Path) -> None:
    fig.tight_layout()
    fig.savefig(path, dpi=DPI)


def _figures(runs: Sequence[RecordedRun], labels: Sequence[str], out: Path) -> None:
    # Trajectory: true geometry (equal aspect, Fig. 6) next to a view with the east
    # axis stretched, where metre-scale deviations from a 100 m long route show.
    fig, (ax_equal, ax_zoom) = _figure(1, 2, figsize=(10, 6.5),
                                       gridspec_kw={'width_ratios': [1, 2]})
    _plot_trajectory(ax_equal, runs, labels, equal=True)
    ax_equal.set_title('x-y plane (equal scale)', fontsize=10)
    _plot_trajectory(ax_zoom, runs, labels, equal=False)
    _fit_east(ax_zoom, runs)
    ax_zoom.set_title('east axis stretched', fontsize=10)
    _legend(ax_zoom, loc='best')
    _save(fig, out / 'trajectory.png')

    fig, ax = _figure(figsize=(8, 4))
    _plot_cross_track(ax, runs, labels)
    _legend(ax)
    _save(fig, out / 'cross_track_error.png')

    fig, axes = _figure(2, 1, figsize=(8, 6), sharex=True)
    _plot_heading(axes, runs, labels)
    axes[1].set_xlabel('time (s)')
    axes[0].set_xlabel('')
    _legend(axes[0])
    _legend(axes[1])
    _save(fig, out / 'heading.png')

    fig, ax = _figure(figsize=(8, 4))
    _plot_rudder(ax, runs, labels)
    _legend(ax)
    _save(fig, out / 'rudder.png')

    fig, ax = _figure(figsize=(8, 4))
    _plot_l_bar(ax, runs, labels)
    _legend(ax)
    _save(fig, out / 'los_parameter.png')

    fig, axes = _figure(2, 2, figsize=(12, 8))
    _plot_trajectory(axes[0, 0], runs, labels, equal=False)
    _fit_east(axes[0, 0], runs)
    axes[0, 0].set_title('trajectory (east axis stretched)', fontsize=10)
    _legend(axes[0, 0])
    _plot_cross_track(axes[0, 1], runs, labels)
    axes[0, 1].set_title('cross-track error', fontsize=10)
    _plot_rudder(axes[1, 0], runs, labels)
    axes[1, 0].set_title('rudder angle', fontsize=10)
    _legend(axes[1, 0])
    for i, (run, label) in enumerate(zip(runs, labels)):
        axes[1, 1].plot(run.log['t'], _deg(run.log['psi_bar']), label=label, **_style(i))
    axes[1, 1].axhline(0.0, color='0.3', linewidth=0.6)
    _time_axes(axes[1, 1], 'relative heading psi_bar (deg)')
    axes[1, 1].set_title('heading relative to the path', fontsize=10)
    _save(fig, out / 'overview.png')


def run_metrics(run: RecordedRun) -> dict:
    """
    Return the metrics of one recorded run (``compute_metrics`` on its log).

    Parameters
    ----------
    run : RecordedRun
        A recording turned into the offline log format; its rudder limit (rad) and
        control period (s) are the ones found in the recording.

    Returns
    -------
    dict
        The metrics of :func:`ship_los_mpc.core.metrics.compute_metrics`.

    """
    # Without a known limit no sample counts as saturated (documented in metrics.md).
    delta_max = run.delta_max if run.delta_max is not None else math.inf
    period = run.control_period if run.control_period is not None else 0.0
    return compute_metrics(run.log, delta_max, period)


def _cell(value, scale: float) -> str:
    if value is None:
        return '-'
    if isinstance(value, list):
        return ', '.join(f'{v * scale:.3g}' for v in value) if value else '-'
    return f'{value * scale:.3g}'


def metrics_table(entries: Sequence[dict]) -> str:
    """
    Return the Markdown table of the runs' metrics, one row per run.

    Parameters
    ----------
    entries : sequence of dict
        One dict per run with ``label`` and ``metrics`` (as in ``metrics.json``).

    """
    header = ['run'] + [title for _, title, _ in TABLE_COLUMNS]
    lines = ['| ' + ' | '.join(header) + ' |', '|' + '---|' * len(header)]
    for entry in entries:
        label = str(entry['label']).replace('|', '\\|')
        cells = [_cell(entry['metrics'].get(key), scale) for key, _, scale in TABLE_COLUMNS]
        lines.append('| ' + ' | '.join([label] + cells) + ' |')
    return '\n'.join(lines) + '\n'


def _notes(entries: Sequence[dict]) -> str:
    lines = ['', 'Metrics from the recorded messages alone '
             '(ship_los_mpc.core.metrics.compute_metrics). Overshoot: largest excursion '
             'to the far side of the path per segment; settling: |e| within 5 % of its '
             'initial value for good on the first segment; rudder saturated: time with '
             '|delta| within '
             '1e-3 rad of the limit.', '']
    for entry in entries:
        limit = entry['delta_max_rad']
        limit_text = (f'{math.degrees(limit):.4g} deg' if limit is not None
                      else 'unknown (saturated time not counted)')
        notes = f'; {"; ".join(entry["warnings"])}' if entry['warnings'] else ''
        lines.append(f'- {entry["label"]}: {entry["metrics"]["samples"]} samples, '
                     f'control period {entry["control_period_s"]} s, rudder limit '
                     f'{limit_text} ({entry["delta_max_source"]}){notes}.')
    return '\n'.join(lines) + '\n'


def _json_ready(value):
    """Return ``value`` with non-finite floats as None (JSON has no NaN)."""
    if isinstance(value, dict):
        return {key: _json_ready(item) for key, item in value.items()}
    if isinstance(value, (list, tuple)):
        return [_json_ready(item) for item in value]
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


def write_report(recordings: list[Path], out: Path, labels: list[str] | None = None) -> dict:
    """
    Write the figures, ``metrics.md`` and ``metrics.json`` of recordings, overlaid.

    Parameters
    ----------
    recordings : list of pathlib.Path
        MCAP files written by the recorder (a truncated file yields what it holds).
    out : pathlib.Path
        Output folder, created if missing.
    labels : list of str or None
        Legend label per recording; default: each file's stem.

    Returns
    -------
    dict
        The content of ``metrics.json``: ``{'runs': [{label, recording, control_period_s,
        delta_max_rad, delta_max_source, warnings, metrics}, ...]}``.

    Raises
    ------
    ValueError
        If there are no recordings or the labels do not pair up with them.
    RecordingReadError
        If a recording cannot be opened, is not an MCAP file or holds no readable
        odometry.

    """
    recordings = [Path(p) for p in recordings]
    if not recordings:
        raise ValueError('no recordings given')
    if labels is None:
        labels = [p.stem for p in recordings]
    if len(labels) != len(recordings):
        raise ValueError(f'{len(labels)} labels for {len(recordings)} recordings')
    runs = [load_recording(path) for path in recordings]
    for path, run in zip(recordings, runs):
        if run.log['t'].size == 0:
            damage = f' ({"; ".join(run.warnings)})' if run.warnings else ''
            raise RecordingReadError(f'{path}: no readable odometry messages{damage}')
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    entries = []
    for path, label, run in zip(recordings, labels, runs):
        entries.append({
            'label': label,
            'recording': str(path),
            'control_period_s': run.control_period,
            'delta_max_rad': run.delta_max,
            'delta_max_source': run.delta_max_source,
            'warnings': list(run.warnings),
            'metrics': run_metrics(run),
        })
    _figures(runs, labels, out)
    (out / 'metrics.md').write_text(metrics_table(entries) + _notes(entries))
    document = _json_ready({'runs': entries})
    (out / 'metrics.json').write_text(json.dumps(document, indent=2, allow_nan=False) + '\n')
    return document
