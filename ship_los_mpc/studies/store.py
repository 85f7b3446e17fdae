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
The results of a study in its folder, written as runs finish.

- ``journal.jsonl``: one JSON line per finished run, appended and flushed to disk as the run
  arrives: the record from which everything else is rebuilt (a torn last line, from a kill
  in mid-write, is ignored).
- ``results.csv``: appended and flushed per run as well (so it is readable at any moment),
  rewritten in run order when the study ends or is interrupted.
- ``results.parquet`` (pyarrow): rewritten atomically every few seconds and at the end.

Resuming into the same folder reads the journal: runs whose key is there with a status other
than ``failed`` are not run again; the last line of a key wins, so the tables hold each run
once.
"""

from __future__ import annotations

import csv
import json
import math
import os
from pathlib import Path
import time
from typing import Any, Iterable, Mapping, Sequence

from ship_los_mpc.studies.runner import FAILED

JOURNAL = 'journal.jsonl'
CSV = 'results.csv'
PARQUET = 'results.parquet'
#: Seconds between two rewrites of the parquet file while runs arrive.
PARQUET_INTERVAL = 2.0


def read_journal(path: Path) -> dict[str, dict]:
    """Return ``{key: row}`` of a journal (the last row of each key), ignoring a torn line."""
    rows: dict[str, dict] = {}
    if not path.is_file():
        return rows
    with open(path) as stream:
        for line in stream:
            try:
                row = json.loads(line)
            except json.JSONDecodeError:
                continue  # a line cut short by a kill
            if isinstance(row, dict) and 'key' in row:
                rows[row['key']] = row
    return rows


def csv_cell(value: Any) -> str:
    """Return ``value`` as a CSV cell: floats in full precision, lists as JSON, None empty."""
    if value is None:
        return ''
    if isinstance(value, bool):
        return 'true' if value else 'false'
    if isinstance(value, float):
        return repr(value) if math.isfinite(value) else str(value)
    if isinstance(value, (list, tuple)):
        return json.dumps(list(value))
    return str(value)


def write_parquet(rows: Sequence[Mapping[str, Any]], columns: Sequence[str],
                  path: Path) -> None:
    """Write ``rows`` (in order) to ``path`` atomically (a temporary file, then a rename)."""
    import pyarrow as pa
    import pyarrow.parquet as pq
    data = {column: [row.get(column) for row in rows] for column in columns}
    arrays = []
    for column in columns:
        values = data[column]
        if any(isinstance(v, float) for v in values) and all(
                v is None or isinstance(v, (int, float)) and not isinstance(v, bool)
                for v in values):
            values = [None if v is None else float(v) for v in values]
        arrays.append(pa.array(values))
    table = pa.Table.from_arrays(arrays, names=list(columns))
    temporary = path.with_name(path.name + '.tmp')
    pq.write_table(table, temporary)
    os.replace(temporary, path)


def read_parquet(path: str | Path) -> list[dict]:
    """Return the rows of a ``results.parquet`` as dicts."""
    import pyarrow.parquet as pq
    return pq.read_table(path).to_pylist()


class ResultStore:
    """
    The results folder of one study.

    Parameters
    ----------
    out : pathlib.Path
        The folder (created).
    columns : sequence of str
        Columns of a row, in order.
    order : mapping
        ``{key: run id}`` of the study's runs: the tables hold these keys, by run id.

    """

    def __init__(self, out: Path, columns: Sequence[str], order: Mapping[str, int]) -> None:
        self.out = out
        self.columns = list(columns)
        self.order = dict(order)
        out.mkdir(parents=True, exist_ok=True)
        journal = read_journal(out / JOURNAL)
        self.rows = {key: row for key, row in journal.items() if key in self.order}
        self.foreign = len(journal) - len(self.rows)
        self._journal = open(out / JOURNAL, 'a')
        self._written_at = 0.0
        self._dirty = False
        self.write_tables()
        self._csv_stream = open(out / CSV, 'a', newline='')
        self._csv = csv.writer(self._csv_stream)

    def done(self) -> set[str]:
        """Return the keys that need no run: finished, not failed."""
        return {key for key, row in self.rows.items() if row.get('status') != FAILED}

    def add(self, row: Mapping[str, Any]) -> None:
        """Record a finished run: journal and CSV line flushed to disk now."""
        row = {column: row.get(column) for column in self.columns}
        self._journal.write(json.dumps(row) + '\n')
        self._journal.flush()
        os.fsync(self._journal.fileno())
        self._csv.writerow([csv_cell(row[column]) for column in self.columns])
        self._csv_stream.flush()
        self.rows[row['key']] = row
        self._dirty = True
        if time.monotonic() - self._written_at > PARQUET_INTERVAL:
            self.write_parquet()

    def ordered(self) -> list[dict]:
        """Return the rows in run-id order, with the run ids of this study."""
        rows = []
        for key, row in sorted(self.rows.items(), key=lambda item: self.order[item[0]]):
            rows.append({**row, 'run': self.order[key]})
        return rows

    def write_parquet(self) -> None:
        """Rewrite ``results.parquet`` from the rows so far."""
        write_parquet(self.ordered(), self.columns, self.out / PARQUET)
        self._written_at = time.monotonic()
        self._dirty = False

    def write_tables(self) -> None:
        """Rewrite ``results.csv`` and ``results.parquet`` in run order."""
        rows = self.ordered()
        temporary = self.out / (CSV + '.tmp')
        with open(temporary, 'w', newline='') as stream:
            writer = csv.writer(stream)
            writer.writerow(self.columns)
            for row in rows:
                writer.writerow([csv_cell(row.get(column)) for column in self.columns])
        os.replace(temporary, self.out / CSV)
        self.write_parquet()

    def close(self) -> None:
        """Close the files; write the tables in run order from the journal."""
        self._csv_stream.close()
        self._journal.close()
        # The journal is the record: an interrupt (Ctrl-C) that lands between a row's
        # journal line and the rest of add() must not leave that row out of the tables.
        journal = read_journal(self.out / JOURNAL)
        self.rows = {key: row for key, row in journal.items() if key in self.order}
        self.write_tables()


def rows_equal(a: Iterable[Mapping], b: Iterable[Mapping], ignore: Sequence[str]) -> list[str]:
    """Return the differences between two row lists (empty when equal, ``ignore`` aside)."""
    differences = []
    a, b = list(a), list(b)
    if len(a) != len(b):
        return [f'{len(a)} rows against {len(b)}']
    for left, right in zip(a, b):
        for column in set(left) | set(right):
            if column in ignore:
                continue
            if left.get(column) != right.get(column):
                differences.append(f'run {left.get("run")} {column}: {left.get(column)!r} != '
                                   f'{right.get(column)!r}')
    return differences
