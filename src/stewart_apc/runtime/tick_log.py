"""The tick log: one CSV row per tick, readable even if the process dies mid-run.

The header goes out (flushed) before the first tick; rows are flushed in blocks of
``block`` ticks, so a crash loses at most one block and never leaves a torn header.
"""

import csv
from pathlib import Path


class TickLog:
    def __init__(self, path: str | Path, columns: list[str], block: int = 10):
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self.columns = columns
        self._file = self.path.open("w", newline="")
        self._writer = csv.writer(self._file)
        self._writer.writerow(columns)
        self._file.flush()
        self._block = block
        self._pending = 0
        self.rows = 0

    def write(self, row: list) -> None:
        self._writer.writerow(row)
        self.rows += 1
        self._pending += 1
        if self._pending >= self._block:
            self._file.flush()
            self._pending = 0

    def close(self) -> None:
        if not self._file.closed:
            self._file.flush()
            self._file.close()
