"""The CLI's tables: every number whole at any width, in a terminal or piped. A table is printed as a
table when each cell fits whole (prose columns wrap between words, never inside one); when it does not,
each row is printed as a record: its first cell, then `column value` pairs, wrapped between pairs."""

from __future__ import annotations

import textwrap
from collections.abc import Iterable, Sequence
from dataclasses import dataclass

NOT_MEASURED = "-"


@dataclass(frozen=True)
class Column:
    header: str
    prose: bool = False  # text that may wrap between words; a number, a key or a path never wraps
    right: bool = True


def cell(value: object, digits: int = 6) -> str:
    """A value as a table shows it: floats to `digits` significant digits, None as not measured."""
    if value is None:
        return NOT_MEASURED
    if isinstance(value, float):
        return f"{value:.{digits}g}"
    if isinstance(value, list | tuple):
        return "[" + ", ".join(cell(v, digits) for v in value) + "]"
    return str(value)


def plural(count: int, noun: str, nouns: str | None = None) -> str:
    return f"{count} {noun if count == 1 else nouns or noun + 's'}"


def _least_width(columns: Sequence[Column], rows: list[list[str]]) -> int:
    """The narrowest the table can be with every cell whole: a prose column as wide as its longest word;
    each column padded by a space either side, the columns parted by a space."""
    def least(i: int, column: Column) -> int:
        texts = [column.header, *(row[i] for row in rows)]
        if column.prose:
            return max(len(word) for text in texts for word in text.split() or [""])
        return max(len(text) for text in texts)

    return sum(least(i, c) for i, c in enumerate(columns)) + 3 * len(columns) - 1


def show(title: str, columns: Sequence[Column | str], rows: Iterable[Sequence[object]], digits: int = 6,
         console=None) -> None:
    """Print a table titled `title`; a column given as a string is a prose column (labels, keys)."""
    from rich import box
    from rich.console import Console
    from rich.measure import Measurement
    from rich.table import Table

    console = console or Console()
    spec = [Column(c, prose=True, right=False) if isinstance(c, str) else c for c in columns]
    texts = [[cell(v, digits) for v in row] for row in rows]
    table = Table(title=title, box=box.SIMPLE_HEAD, show_edge=False)
    for column in spec:
        table.add_column(column.header, justify="right" if column.right else "left", no_wrap=not column.prose,
                         overflow="fold")
    for row in texts:
        table.add_row(*row)
    if _least_width(spec, texts) <= console.width:
        if len(title) > min(console.width, Measurement.get(console, console.options, table).maximum):
            table.title = None  # wider than its table: wrapped between words at the console's width, a path whole
            wrapped = textwrap.fill(title, console.width, break_long_words=False, break_on_hyphens=False)
            console.print(wrapped, highlight=False, markup=False, soft_wrap=True)
        console.print(table)
        return
    console.print(title, highlight=False, markup=False)
    for row in texts:
        console.print(_record(spec, row, console.width), highlight=False, markup=False, soft_wrap=True)


def _record(columns: Sequence[Column], row: list[str], width: int, indent: str = "  ") -> str:
    """A row as lines: its first cell, then `header value` pairs, indented, wrapped between pairs (a row of
    a label and one value: `label: value`, the value on a line of its own if the two do not fit)."""
    if len(row) == 2:
        joined = f"{row[0]}: {row[1]}"
        return joined if len(joined) <= width else f"{row[0]}:\n{indent}{row[1]}"
    lines, line = [row[0]], ""
    for column, text in zip(columns[1:], row[1:]):
        pair = f"{column.header} {text}" if column.header else text
        if line and len(indent) + len(line) + 3 + len(pair) > width:
            lines.append(indent + line)
            line = ""
        line = f"{line}   {pair}" if line else pair
    if line:
        lines.append(indent + line)
    return "\n".join(lines)
