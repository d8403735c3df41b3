"""The `hil` command in this process, and its tables read back: each cell of a row by its column's
header, whichever layout the width chose (a table, or a record per row)."""

from __future__ import annotations

import contextlib
import hashlib
import io
import math
from pathlib import Path

from hil.cli import main


def cli(*args: object) -> tuple[int, str, str]:
    """(exit code, stdout, stderr) of `hil ARGS`."""
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        code = main([str(a) for a in args])
    return code, out.getvalue(), err.getvalue()


def row(text: str, label: str, headers: list[str]) -> dict[str, str]:
    """The cells of the row whose first cell is `label`, by header: from a table line, a record's
    `label: value` (one-value tables) or a record's indented `header value` pairs."""
    lines = text.splitlines()
    for i, line in enumerate(lines):
        stripped = line.strip()
        if len(headers) == 1 and stripped.startswith(label + ":"):
            value = stripped[len(label) + 1:].strip() or lines[i + 1].strip()
            return {headers[0]: value}
        if stripped == label and len(headers) > 1:
            pairs = []
            for following in lines[i + 1:]:
                if not following.startswith("  "):
                    break
                pairs.extend(p.strip() for p in following.strip().split("   ") if p.strip())
            cells = {}
            for pair in pairs:  # the longest header a pair begins with ("B - A" before "B")
                header = max((h for h in headers if pair.startswith(h + " ")), key=len)
                cells[header] = pair[len(header) + 1:]
            return cells
        for head, tail in _wrapped(label):  # a prose label may wrap between its words
            if stripped.startswith(head + " ") and (not tail or lines[i + 1].strip() == tail):
                rest = stripped[len(head):].strip()
                cells = [rest] if len(headers) == 1 else rest.split()
                if len(cells) == len(headers):
                    return dict(zip(headers, cells))
    raise AssertionError(f"no row {label!r} in:\n{text}")


def _wrapped(label: str) -> list[tuple[str, str]]:
    """The label whole, then split between its words: (first line, second line)."""
    words = label.split(" ")
    return [(label, "")] + [(" ".join(words[:k]), " ".join(words[k:])) for k in range(len(words) - 1, 0, -1)]


def number(shown: str) -> float | None:
    """A cell as the number it shows ("-": not measured)."""
    return None if shown == "-" else float(shown)


def shows(shown: str, value: float | None, digits: int) -> bool:
    """Whether a cell stands for `value` to the `digits` significant digits it was printed with."""
    parsed = number(shown)
    if parsed is None or value is None:
        return parsed is None and value is None
    return math.isclose(parsed, value, rel_tol=0.51 * 10 ** (1 - digits), abs_tol=1e-300)


def widest(text: str) -> int:
    return max((len(line) for line in text.splitlines()), default=0)


def tree_digest(*folders: Path) -> dict[str, str]:
    """Every file under the folders by path, with its sha256: what a command must leave as it was."""
    return {str(p): hashlib.sha256(p.read_bytes()).hexdigest()
            for folder in folders for p in sorted(Path(folder).rglob("*")) if p.is_file()}
