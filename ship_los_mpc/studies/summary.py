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
``summary.md`` and the figures of a study, from its rows.

Aggregates per group (the study's ``group_by``, default the base and every grid item) of
each summarised metric: runs, mean, p5, p50, p95 over the runs that finished (failed runs and
missing values, such as the arrival time of a run that never arrived, are left out and
counted). Figures, unless the study names its own:

- for each numeric grid item: every summarised metric against it, one line per controller
  (``mpc_controller.mode`` if swept, else per base), one panel per base; the line is the mean
  over the other swept items and seeds, the band p5 to p95;
- the distribution of every summarised metric per condition (base and controller, or the
  groups), as box plots.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any, Iterable, Sequence

import numpy as np

from ship_los_mpc.studies.runner import FAILED, STATUSES
from ship_los_mpc.studies.spec import BASE_COLUMN, Study

#: The item that names the controller in figures.
CONTROLLER_ITEM = 'mpc_controller.mode'
PERCENTILES = (5, 50, 95)


def _label(value: Any) -> str:
    if isinstance(value, float):
        return f'{value:g}'
    if isinstance(value, (list, tuple)):
        return '[' + ', '.join(_label(v) for v in value) + ']'
    return str(value)


def _key(value: Any) -> Any:
    return tuple(value) if isinstance(value, list) else value


def group_rows(rows: Sequence[dict], columns: Sequence[str]) -> dict[tuple, list[dict]]:
    """Return ``{group values: rows}`` in the order groups first appear."""
    groups: dict[tuple, list[dict]] = {}
    for row in rows:
        groups.setdefault(tuple(_key(row.get(c)) for c in columns), []).append(row)
    return groups


def values_of(rows: Iterable[dict], metric: str) -> np.ndarray:
    """Return the finite values of ``metric`` in the rows that did not fail."""
    values = []
    for row in rows:
        value = row.get(metric)
        if row.get('status') != FAILED and isinstance(value, (int, float)) and \
                not isinstance(value, bool) and math.isfinite(value):
            values.append(float(value))
    return np.array(values)


def aggregate(values: np.ndarray) -> dict[str, float]:
    """Return mean and percentiles of ``values`` (NaN when empty)."""
    if values.size == 0:
        return {'mean': math.nan, **{f'p{p}': math.nan for p in PERCENTILES}}
    out = {'mean': float(np.mean(values))}
    for p in PERCENTILES:
        out[f'p{p}'] = float(np.percentile(values, p))
    return out


def _number(value: float) -> str:
    return '' if math.isnan(value) else f'{value:.4g}'


def summary_markdown(study: Study, rows: Sequence[dict], figures: Sequence[Path],
                     out: Path) -> str:
    """Return the text of ``summary.md``."""
    columns = study.groups()
    groups = group_rows(rows, columns)
    counts = {status: sum(1 for r in rows if r.get('status') == status) for status in STATUSES}
    lines = [f'# Study {study.name}', '',
             f'{len(rows)} runs: ' + ', '.join(f'{n} {s}' for s, n in counts.items()) + '.',
             f'Base files: {", ".join(p.name for p in study.bases)}.', '']
    swept = ', '.join(f'`{item.address}` = {", ".join(_label(v) for v in values)}'
                      for item, values in study.grid.items())
    if swept:
        lines += [f'Grid: {swept}.', '']
    if study.random:
        lines += ['Random (uniform, ' + str(study.samples) + ' samples): ' + ', '.join(
            f'`{item.address}` in [{_label(lo)}, {_label(hi)}]'
            for item, (lo, hi) in study.random.items()) + '.', '']
    if study.seeds:
        lines += [f'Seeds: {study.seeds} per point ('
                  f'{"paired across points" if study.paired_seeds else "per point"}), '
                  f'study seed {study.seed}.', '']
    header = [f'`{c}`' for c in columns] or ['all']
    if all(len(members) == 1 for members in groups.values()):
        # One run per group: its values, one column per metric.
        names = [f'`{m}`' for m in study.metrics]
        lines += ['## Runs', '', '| ' + ' | '.join(header + ['status'] + names) + ' |',
                  '|' + '---|' * (len(header) + 1 + len(names))]
        for values, (row,) in groups.items():
            cells = [_label(v) for v in values] or ['all']
            cells.append(str(row.get('status')))
            cells += [_number(float(v)) if isinstance(v, (int, float)) else ''
                      for v in (row.get(m) for m in study.metrics)]
            lines.append('| ' + ' | '.join(cells) + ' |')
        lines.append('')
        metrics: Sequence[str] = ()
    else:
        metrics = study.metrics
    for metric in metrics:
        lines += [f'## {metric}', '',
                  '| ' + ' | '.join(header + ['runs', 'mean', 'p5', 'p50', 'p95']) + ' |',
                  '|' + '---|' * (len(header) + 5)]
        for values, members in groups.items():
            data = values_of(members, metric)
            stats = aggregate(data)
            cells = [_label(v) for v in values] or ['all']
            cells.append(f'{data.size}/{len(members)}')
            cells += [_number(stats[k]) for k in ('mean', 'p5', 'p50', 'p95')]
            lines.append('| ' + ' | '.join(cells) + ' |')
        lines.append('')
    if figures:
        lines += ['## Figures', '']
        lines += [f'![{figure.stem}]({figure.relative_to(out).as_posix()})' for figure in figures]
        lines.append('')
    return '\n'.join(lines)


def _column_name(column: str) -> str:
    return column.replace('/', '').replace('*', '').replace('[', '_').replace(']', '')


def line_figure(rows: Sequence[dict], metrics: Sequence[str], x: str, by: Sequence[str],
                panels: Sequence[str], path: Path, title: str) -> Path:
    """Draw each metric (rows of panels) against ``x``, one line per ``by`` group."""
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    panel_groups = group_rows(rows, panels) if panels else {(): list(rows)}
    fig, axes = plt.subplots(len(metrics), len(panel_groups), squeeze=False, sharex=True,
                             figsize=(4.2 * len(panel_groups), 2.6 * len(metrics)))
    for column, (panel, panel_rows) in enumerate(panel_groups.items()):
        for line, line_rows in group_rows(panel_rows, by).items():
            by_x = group_rows(line_rows, [x])
            xs = sorted(by_x, key=lambda v: v[0])
            for row_index, metric in enumerate(metrics):
                stats = [aggregate(values_of(by_x[v], metric)) for v in xs]
                xv = [v[0] for v in xs]
                mean = [s['mean'] for s in stats]
                ax = axes[row_index][column]
                label = ', '.join(_label(v) for v in line) or None
                ax.plot(xv, mean, marker='o', label=label)
                if any(len(by_x[v]) > 1 for v in xs):
                    ax.fill_between(xv, [s['p5'] for s in stats], [s['p95'] for s in stats],
                                    alpha=0.2)
                ax.set_ylabel(metric)
                ax.grid(True, alpha=0.3)
                if row_index == 0:
                    ax.set_title(', '.join(_label(v) for v in panel) or title, fontsize=9)
                if row_index == len(metrics) - 1:
                    ax.set_xlabel(x)
        if by:
            axes[0][column].legend(fontsize=7, title=', '.join(by), title_fontsize=7)
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def distribution_figure(rows: Sequence[dict], metrics: Sequence[str], by: Sequence[str],
                        path: Path, title: str) -> Path:
    """Draw box plots of each metric per ``by`` group."""
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    groups = group_rows(rows, by) if by else {('all',): list(rows)}
    fig, axes = plt.subplots(len(metrics), 1, squeeze=False,
                             figsize=(max(5.0, 1.5 * len(groups) + 2), 2.4 * len(metrics)))
    labels = ['\n'.join(_label(v) for v in key) for key in groups]
    for index, metric in enumerate(metrics):
        ax = axes[index][0]
        data = [values_of(members, metric) for members in groups.values()]
        ax.boxplot([d if d.size else np.array([np.nan]) for d in data], showfliers=True)
        ax.set_xticks(range(1, len(labels) + 1))
        ax.set_xticklabels(labels if index == len(metrics) - 1 else [''] * len(labels),
                           fontsize=7)
        ax.set_ylabel(metric, fontsize=8)
        ax.grid(True, axis='y', alpha=0.3)
    fig.suptitle(f'{title}: per {", ".join(by) or "study"}', fontsize=10)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def draw_figures(study: Study, rows: Sequence[dict], out: Path) -> list[Path]:
    """Draw the study's figures (its own, or chosen from the swept items)."""
    rows = [row for row in rows if row.get('status') != FAILED]
    if not rows:
        return []
    folder = out / 'figures'
    swept = [item.address for item in study.grid]
    controller = [CONTROLLER_ITEM] if CONTROLLER_ITEM in swept else []
    panels = [BASE_COLUMN] if len(study.bases) > 1 else []
    paths = []
    if study.figures is not None:
        for index, figure in enumerate(study.figures):
            name = f'{index:02d}_{figure["kind"]}_{figure["metric"]}'
            if figure['kind'] == 'line':
                by = [c for c in figure['by'] if c != BASE_COLUMN]
                paths.append(line_figure(rows, [figure['metric']], figure['x'], by, panels,
                                         folder / f'{name}.png', study.name))
            else:
                paths.append(distribution_figure(rows, [figure['metric']], figure['by'],
                                                 folder / f'{name}.png', study.name))
        return paths
    for item, values in study.grid.items():
        if item.numeric and len(values) > 1:
            by = controller if controller else []
            paths.append(line_figure(rows, study.metrics, item.address, by, panels,
                                     folder / f'{_column_name(item.address)}.png',
                                     f'{study.name}: metrics against {item.address}'))
    condition = panels + controller
    if not condition:
        condition = [c for c in study.groups() if c in swept][:1]
    paths.append(distribution_figure(rows, study.metrics, condition,
                                     folder / 'distributions.png', study.name))
    return paths


def write_summary(study: Study, rows: Sequence[dict], out: Path) -> Path:
    """Write ``summary.md`` and the figures into ``out``; return the summary's path."""
    figures = draw_figures(study, rows, out)
    path = out / 'summary.md'
    path.write_text(summary_markdown(study, rows, figures, out))
    return path
