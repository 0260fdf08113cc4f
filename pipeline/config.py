"""Loading and validating ``dataset.toml``: TOML syntax, a pydantic schema, and messages with lines.

The schema itself (what a dataset states) belongs to the stages; this module only parses, validates,
locates the offending key in the file and resolves the file globs a dataset names.
"""

from __future__ import annotations

import glob
import re
import tomllib
from pathlib import Path
from typing import Any, Sequence

from contract.errors import ConfigError

_HEADER = re.compile(r"^\s*(\[\[?)\s*([^\]]+?)\s*\]\]?\s*(#.*)?$")
_KEY = re.compile(r"^\s*([A-Za-z0-9_\-\.\"' ]+?)\s*=")


def _split_key(text: str) -> list[str]:
    return [p.strip().strip("\"'") for p in text.split(".")]


def locate_key(text: str, loc: Sequence[Any]) -> int | None:
    """1-based line of the TOML key at ``loc`` (a pydantic error location such as
    ``("params", "ingest", "still_tolerance")`` or ``("scenarios", 1, "expect")``), else the line of the
    nearest enclosing table, else ``None``. Handles tables, arrays of tables and dotted keys."""
    loc = [str(p) for p in loc]
    table: list[str] = []
    counters: dict[tuple[str, ...], int] = {}
    best: tuple[int, int] | None = None  # (matched depth, line)
    for lineno, line in enumerate(text.splitlines(), 1):
        m = _HEADER.match(line)
        if m and not line.lstrip().startswith("#"):
            parts = _split_key(m.group(2))
            if m.group(1) == "[[":
                idx = counters.get(tuple(parts), -1) + 1
                counters[tuple(parts)] = idx
                table = parts + [str(idx)]
            else:
                table = parts
            depth = _match_depth(table, loc)
            if depth == len(table) and (best is None or depth > best[0]):
                best = (depth, lineno)
            continue
        k = _KEY.match(line)
        if k and not line.lstrip().startswith("#"):
            path = table + _split_key(k.group(1))
            depth = _match_depth(path, loc)
            if depth == len(path) and (best is None or depth > best[0]):
                best = (depth, lineno)
    return best[1] if best else None


def _match_depth(path: list[str], loc: list[str]) -> int:
    n = 0
    for a, b in zip(path, loc):
        if a != b:
            return n if n == len(path) else -1
        n += 1
    return n if n == len(path) else -1


def load_toml(path: Path) -> tuple[dict[str, Any], str]:
    if not path.is_file():
        raise ConfigError(f"{path}: no such file (a dataset folder needs a dataset.toml)")
    data = path.read_bytes()
    try:
        text = data.decode("utf-8-sig")
    except UnicodeDecodeError as e:
        line = data[: e.start].count(b"\n") + 1
        raise ConfigError(f"{path}:{line}: not UTF-8 (byte {data[e.start]:#04x} at offset {e.start}); TOML files are "
                          f"UTF-8: save it as UTF-8") from None
    try:
        return tomllib.loads(text), text
    except tomllib.TOMLDecodeError as e:
        raise ConfigError(f"{path}: invalid TOML: {e}") from None


def _tuples(v):
    if isinstance(v, dict):
        return {k: _tuples(x) for k, x in v.items()}
    if isinstance(v, list):
        return tuple(_tuples(x) for x in v)
    return v


def validate(model: type, data: dict[str, Any], text: str, path: Path, context: dict | None = None):
    """Validate ``data`` against the pydantic ``model``, then ask the result for its ``problems()`` (what the
    keys say together) if it has such a method. Raise one ``ConfigError`` that lists every problem, each
    with the file, the line and the dotted key."""
    from pydantic import ValidationError

    try:
        # Strict: a TOML string is never read as a number, nor a boolean as an integer ("20", true); TOML arrays
        # become tuples first (strict tuples take no lists).
        config = model.model_validate(_tuples(data), context=context, strict=True)
    except ValidationError as e:
        found = [_describe(model, err) for err in e.errors()]
    else:
        found = [(list(loc), msg) for loc, msg in getattr(config, "problems", lambda: [])()]
        if not found:
            return config
    located = []
    for loc, msg in found:
        key = ".".join(str(p) if not isinstance(p, int) else f"[{p}]" for p in loc).replace(".[", "[")
        line = locate_key(text, loc)
        where = f"{path}:{line}" if line else str(path)
        located.append((line or 0, f"{where}: {f'key {key!r}: ' if key else ''}{msg}"))
    lines = [ln for _, ln in sorted(located, key=lambda x: x[0])]  # in the order of the file
    if len(lines) == 1:
        raise ConfigError(lines[0])
    raise ConfigError(f"{path}: {len(lines)} problems\n" + "\n".join(f"  {ln}" for ln in lines))


def _describe(model: type, err: dict) -> tuple[list, str]:
    """(the key's location in the file, a message) of one pydantic error."""
    loc = _walk(model, err["loc"])[0]
    msg = err["msg"].removeprefix("Value error, ")
    if err["type"] == "extra_forbidden":
        msg = f"unknown key '{loc[-1]}'"
        allowed = _allowed_keys(model, err["loc"][:-1])
        if allowed:
            msg += f" (allowed here: {', '.join(allowed)})"
    elif err["type"] == "missing":
        msg = "required here, and missing"
    elif err["type"] == "union_tag_invalid":
        tag = err["ctx"]["discriminator"].strip("'")
        loc = loc + [tag]
        msg = f"unknown {tag} {err['ctx']['tag']!r}; one of {err['ctx']['expected_tags']}"
    elif "input" in err and err["type"] not in ("missing", "value_error") and not isinstance(err["input"], dict):
        msg += f", found {err['input']!r}"
    return loc, msg


def _members(annotation: Any) -> list:
    """The pydantic models an annotation may hold (through Optional, tuple, list, Union, Annotated)."""
    from typing import get_args

    from pydantic import BaseModel

    if isinstance(annotation, type) and issubclass(annotation, BaseModel):
        return [annotation]
    return [m for a in get_args(annotation) for m in _members(a)]


def _walk(model: type, loc: Sequence[Any]) -> tuple[list, list]:
    """A pydantic error location as a path of keys in the file, and the models that may sit there. The
    tag pydantic inserts for a discriminated union (``source.csv.topic``) is not a key (``source.topic``)."""
    out, current = [], [model]
    for part in loc:
        if isinstance(part, int):
            out.append(part)
            continue
        fields = [m for m in current if str(part) in m.model_fields]
        if fields:
            out.append(part)
            current = _members(fields[0].model_fields[str(part)].annotation)
            continue
        tagged = [m for m in current if any(str(part) in getattr(f.annotation, "__args__", ())
                                           for f in m.model_fields.values())]
        if tagged and len(current) > 1:
            current = tagged[:1]  # the union member this tag selects: not a key of its own
            continue
        out.append(part)
        current = []
    return out, current


def _allowed_keys(model: type, loc: Sequence[Any]) -> list[str]:
    """Field names of the sub-model at ``loc`` (a pydantic location), for 'unknown key' messages."""
    current = _walk(model, loc)[1]
    return sorted(current[0].model_fields) if len(current) == 1 else []


def resolve_files(folder: Path, patterns: Sequence[str], allow_outside: bool, where: str) -> list[Path]:
    """Expand ``patterns`` (globs relative to ``folder``) to sorted, de-duplicated files.

    A pattern that leaves ``folder`` is an error unless ``allow_outside`` (the dataset said so explicitly);
    a pattern that matches no file is an error. ``where`` names the key in messages."""
    root = folder.resolve()
    out: list[Path] = []
    for pat in patterns:
        if Path(pat).is_absolute() and not allow_outside:
            raise ConfigError(f"{where}: '{pat}' is an absolute path; paths are relative to the dataset folder "
                              f"(set source.allow_outside = true to read files outside it)")
        matches = sorted(glob.glob(str(folder / pat), recursive=True))
        files = [Path(m) for m in matches if Path(m).is_file()]
        if not files:
            raise ConfigError(f"{where}: '{pat}' matches no file under {folder}")
        for f in files:
            if not allow_outside and not f.resolve().is_relative_to(root):
                raise ConfigError(f"{where}: '{pat}' points outside the dataset folder {folder} "
                                  f"(set source.allow_outside = true to allow it)")
            if f not in out:
                out.append(f)
    return out
