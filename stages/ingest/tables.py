"""Text tables with line numbers: every parse error names the file, the line and the column."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from contract.errors import InputError


@dataclass
class RawDemo:
    """A demo as read, before normalisation. ``records`` holds, per sample, the line (text formats) or
    message number (MCAP) it came from, so later checks can name it; ``record_label`` says which."""

    name: str
    source: str
    time: np.ndarray
    values: np.ndarray
    records: np.ndarray
    channels: tuple[str, ...]
    units: tuple[str, ...]
    kind: str
    tracking: np.ndarray | None = None
    joints: tuple[str, ...] = ()
    record_label: str = "line"
    stats: dict = field(default_factory=dict)


def decode_text(display: str, data: bytes) -> list[tuple[int, str]]:
    """Non-blank lines with their 1-based numbers. An empty file is an error."""
    if not data.strip():
        raise InputError(f"{display}: the file is empty")
    try:
        text = data.decode("utf-8-sig")  # a byte-order mark (Excel's "CSV UTF-8") is valid input
    except UnicodeDecodeError as e:
        line = data[: e.start].count(b"\n") + 1
        raise InputError(f"{display}, line {line}: not UTF-8 text (byte {e.start}); is this the right "
                         f"format?") from None
    return [(i, ln) for i, ln in enumerate(text.splitlines(), 1) if ln.strip()]


def numeric_table(display: str, rows: list[list[str]], linenos: list[int], columns: list[str],
                  what: str = "") -> np.ndarray:
    """Convert rows of text fields to a float64 array of shape (n_rows, len(columns)).

    Raises ``InputError`` naming the line for a wrong field count, and the line and column for a
    non-numeric, NaN or infinite field."""
    ncol = len(columns)
    for fields, ln in zip(rows, linenos):
        if len(fields) != ncol:
            raise InputError(f"{display}, line {ln}: expected {ncol} fields{what}, found {len(fields)}")
    if not rows:
        return np.empty((0, ncol))
    if "_" in "".join(map("".join, rows)):  # Python's float() reads "1_0" as 10: no text format means that
        for fields, ln in zip(rows, linenos):
            for j, x in enumerate(fields):
                if "_" in x:
                    raise InputError(f"{display}, line {ln}, column {j + 1} ({columns[j]}): expected a number, "
                                     f"found {x.strip()!r}")
    try:
        table = np.array(rows, dtype=np.float64)
    except ValueError:
        for fields, ln in zip(rows, linenos):
            for j, x in enumerate(fields):
                try:
                    float(x)
                except ValueError:
                    raise InputError(f"{display}, line {ln}, column {j + 1} ({columns[j]}): expected a number, "
                                     f"found {x.strip()!r}") from None
        raise  # pragma: no cover - numpy and float() disagree
    bad = ~np.isfinite(table)
    if bad.any():
        i, j = np.argwhere(bad)[0]
        raise InputError(f"{display}, line {linenos[i]}, column {j + 1} ({columns[j]}): expected a finite "
                         f"number, found {rows[i][j].strip()!r}")
    return table


def split_csv(lines: list[tuple[int, str]], trailing_comma: bool = False) -> tuple[list[list[str]], list[int]]:
    rows, linenos = [], []
    for ln, text in lines:
        text = text.strip()
        if trailing_comma and text.endswith(","):
            text = text[:-1]
        rows.append(text.split(","))
        linenos.append(ln)
    return rows, linenos
