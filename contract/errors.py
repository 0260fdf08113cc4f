"""Errors the runner maps to exit codes.

``InputError`` (bad input data) and ``ConfigError`` (bad ``dataset.toml`` or wiring) both end a run with
exit code 2 and one message that names the file and the line, record or key. Stages raise ``InputError``
(naming the raw file and line or record) or ``ConfigError`` (naming the dataset key); anything else a stage
raises is a bug and ends the run with exit code 1.
"""

from __future__ import annotations

from typing import Sequence


class InputError(ValueError):
    """Bad input data: the message names the file and the line or record, what was expected and found."""


class ConfigError(ValueError):
    """Bad configuration: the message names the file and the key (and its line where it has one).

    A stage does not know which file its configuration came from: it gives ``key``, the key's location in
    ``dataset.toml`` (e.g. ``("source", "units", "X")`` or ``("scenarios", 0, "goal")``), and the runner
    puts the file and the line in front of the message."""

    def __init__(self, message: str, key: Sequence[str | int] | None = None):
        super().__init__(message)
        self.key = tuple(key) if key is not None else None
