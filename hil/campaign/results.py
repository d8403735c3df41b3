"""A campaign's results as they finish: each case's row appended to DIR/cases.jsonl and flushed to the
disk before the next is taken (a killed campaign loses no finished case; `--resume` reads it back), and
DIR/results.parquet rebuilt from those rows, atomically, every few seconds and at the end."""

from __future__ import annotations

import io
import json
import os
import time
from pathlib import Path
from typing import TYPE_CHECKING, Any

from hil.reporting.files import write_atomically
from hil.scenario.schema import field_unit
from hil.summary import TEXT, unit_of

if TYPE_CHECKING:  # pyarrow where a table is written or read: a run's report page needs none (14 ms of hil run)
    import pyarrow as pa

JOURNAL = "cases.jsonl"
TABLE = "results.parquet"
SUMMARY = "campaign.json"
LEAD = ("case", "seed", "status", "reason")  # the first columns; the rest in the order they first appear


class Results:
    def __init__(self, out_dir: Path, resume: bool, every_s: float = 5.0) -> None:
        self.path = out_dir / JOURNAL
        self.table_path = out_dir / TABLE
        self._rows: dict[int, dict[str, Any]] = dict(read_journal(self.path)) if resume else {}
        self._every, self._written = every_s, 0.0
        if resume:
            _cut_torn_line(self.path)
        self._file = open(self.path, "a" if resume else "w", encoding="utf-8")  # noqa: SIM115 (closed in close())

    @property
    def done(self) -> set[int]:
        return set(self._rows)

    @property
    def rows(self) -> list[dict[str, Any]]:
        return [self._rows[k] for k in sorted(self._rows)]

    def add(self, row: dict[str, Any]) -> None:
        """Record a finished case, on the disk before this returns; a case already recorded is not again."""
        if row["case"] in self._rows:
            return
        self._file.write(json.dumps(row) + "\n")
        self._file.flush()
        os.fsync(self._file.fileno())
        self._rows[row["case"]] = row
        if time.monotonic() - self._written > self._every:
            self.write_table()

    def write_table(self) -> None:
        import pyarrow.parquet as pq

        buffer = io.BytesIO()
        pq.write_table(table(self.rows), buffer)
        write_atomically(self.table_path, buffer.getvalue())
        self._written = time.monotonic()

    def close(self) -> None:
        self._file.close()
        self.write_table()


def read_journal(path: Path) -> list[tuple[int, dict[str, Any]]]:
    """The rows a journal holds, by case; a last line the campaign was killed while writing is left out."""
    rows = []
    if path.is_file():
        for line in path.read_text(encoding="utf-8").splitlines():
            try:
                row = json.loads(line)
            except json.JSONDecodeError:
                continue
            rows.append((int(row["case"]), row))
    return rows


def _cut_torn_line(path: Path) -> None:
    if path.is_file():
        data = path.read_bytes()
        whole = data[:data.rfind(b"\n") + 1]
        if whole != data:
            path.write_bytes(whole)


def unit(column: str) -> str | None:
    """A column's unit: a summary key's, a dispersed scenario field's, or the case's own columns'."""
    return {"case": "1", "seed": "1", "status": TEXT, "reason": TEXT}.get(column) or unit_of(column) or \
        field_unit(column)


def table(rows: list[dict[str, Any]]) -> pa.Table:
    """One row per case and a column for every key any row has (null where a row has none); each field
    carries its unit in its metadata (`unit`)."""
    import pyarrow as pa

    names = list(LEAD) + [k for k in dict.fromkeys(k for row in rows for k in row) if k not in LEAD]
    columns = {name: _column([row.get(name) for row in rows]) for name in names}
    fields = [pa.field(name, array.type, metadata={"unit": unit(name) or ""}) for name, array in columns.items()]
    return pa.Table.from_arrays(list(columns.values()), schema=pa.schema(fields))


def _column(values: list[Any]) -> pa.Array:
    import pyarrow as pa

    try:
        return pa.array(values)
    except (pa.ArrowInvalid, pa.ArrowTypeError):  # values of several kinds (a choice of mixed types): as JSON text
        return pa.array([None if v is None else json.dumps(v) for v in values], pa.string())


def read_table(out_dir: Path) -> list[dict[str, Any]]:
    """results.parquet as rows (nulls left out, as the journal has them)."""
    import pyarrow.parquet as pq

    return [{k: v for k, v in row.items() if v is not None} for row in pq.read_table(out_dir / TABLE).to_pylist()]
