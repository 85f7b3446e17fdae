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
"""Progress of a study: a rich bar on a terminal, one plain line per interval otherwise."""

from __future__ import annotations

import sys
import time
from typing import Callable, TextIO

#: Seconds between two plain progress lines.
PLAIN_INTERVAL = 10.0


def _duration(seconds: float) -> str:
    if seconds != seconds or seconds == float('inf'):
        return '?'
    seconds = int(round(seconds))
    if seconds >= 3600:
        return f'{seconds // 3600} h {seconds % 3600 // 60:02d} min'
    if seconds >= 60:
        return f'{seconds // 60} min {seconds % 60:02d} s'
    return f'{seconds} s'


class Progress:
    """
    Count runs done and failed; show rate and time left.

    Parameters
    ----------
    total : int
        Runs of the study.
    done : int
        Runs already done (resumed).
    label : str
        Shown before the counts.
    unit : str
        What is counted (``runs``, ``trials``).
    stream : file, optional
        Where progress goes (default standard error).
    interval : float
        Seconds between plain lines.
    terminal : bool, optional
        Force the rich bar (True) or plain lines (False); default: whether ``stream`` is a
        terminal.

    """

    def __init__(self, total: int, done: int = 0, label: str = 'runs', unit: str = 'runs',
                 stream: TextIO | None = None, interval: float = PLAIN_INTERVAL,
                 terminal: bool | None = None, clock: Callable[[], float] = time.monotonic):
        self.total = total
        self.done = done
        self.failed = 0
        self.label = label
        self.unit = unit
        self.stream = stream if stream is not None else sys.stderr
        self.interval = interval
        self.clock = clock
        self.started = clock()
        self.first = done
        self._last_line = self.started
        self._bar = None
        if terminal is None:
            terminal = hasattr(self.stream, 'isatty') and self.stream.isatty()
        if terminal:
            self._start_rich()

    def _start_rich(self) -> None:
        from rich.console import Console
        from rich.progress import (BarColumn, MofNCompleteColumn, Progress as RichProgress,
                                   TextColumn, TimeElapsedColumn, TimeRemainingColumn)
        self._bar = RichProgress(
            TextColumn('[bold]{task.description}'), BarColumn(), MofNCompleteColumn(),
            TextColumn('{task.fields[failed]} failed'), TextColumn('{task.fields[rate]}'),
            TimeElapsedColumn(), TextColumn('left'), TimeRemainingColumn(),
            console=Console(file=self.stream), transient=False)
        self._bar.start()
        self._task = self._bar.add_task(self.label, total=self.total, completed=self.done,
                                        failed=0, rate='')

    def rate(self) -> float:
        """Return units per second since the start (resumed ones not counted)."""
        elapsed = self.clock() - self.started
        return (self.done - self.first) / elapsed if elapsed > 0 else 0.0

    def line(self) -> str:
        """Return the plain progress line."""
        rate = self.rate()
        left = (self.total - self.done) / rate if rate > 0 else float('nan')
        return (f'{self.label}: {self.done}/{self.total} done, {self.failed} failed, '
                f'{rate:.2f} {self.unit}/s, about {_duration(left)} left')

    def update(self, failed: bool = False) -> None:
        """Count one finished unit (run or trial)."""
        self.done += 1
        self.failed += int(failed)
        if self._bar is not None:
            self._bar.update(self._task, completed=self.done, failed=self.failed,
                             rate=f'{self.rate():.2f} {self.unit}/s')
        elif self.clock() - self._last_line >= self.interval:
            self._last_line = self.clock()
            print(self.line(), file=self.stream, flush=True)

    def close(self) -> None:
        """End the display with the final counts."""
        if self._bar is not None:
            self._bar.stop()
            self._bar = None
        print(self.line(), file=self.stream, flush=True)
