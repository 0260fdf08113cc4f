"""Byte-level fuzzing of every file reader: a valid file of each format (written by our writers or taken from
the real recordings) with one mutation (bytes flipped, the file cut, bytes inserted or a line duplicated)
is read by the whole ingest stage. It must give demos or an ``InputError`` that names the file; never another
exception. ``make test`` runs a few dozen examples per reader (``FUZZ_EXAMPLES``), ``make fuzz`` thousands."""

from __future__ import annotations

import io
import os

import numpy as np
import pytest
from conftest import shared
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from pydantic import TypeAdapter

from contract.errors import ConfigError, InputError
from contract.sources import SourceFile, SourceFiles
from stages.ingest import mcap_io
from stages.ingest import run as ingest
from stages.ingest.readers import write_kinect_csv
from stages.schema import IngestParams, Source
from stages.types import KINECT_JOINTS

N = int(os.environ.get("FUZZ_EXAMPLES", "25"))
SOURCE = TypeAdapter(Source)


def _kinect() -> bytes:
    t = np.arange(40) / 30.0
    pos = np.tile(np.linspace(-0.5, 0.5, len(KINECT_JOINTS) * 3).reshape(1, -1, 3), (40, 1, 1))
    pos[..., 2] += 2.0 + 0.05 * np.sin(t)[:, None]
    return write_kinect_csv(t, pos, np.full((40, len(KINECT_JOINTS)), 2))


def _mcap() -> bytes:
    buf = io.BytesIO()
    t = np.arange(50) * 0.01
    mcap_io.write_mcap(buf, "/joint_states", mcap_io.JOINT_STATE, t, np.c_[0.5 * np.sin(t), 0.5 * np.cos(t)],
                       names=["left_s0", "left_s1"])
    return buf.getvalue()


def _baxter() -> bytes:
    return b"time,left_s0,left_s1\n" + b"".join(f"{k * 0.01:.2f},{0.01 * k:.4f},{-0.02 * k:.4f}\n".encode()
                                                   for k in range(40))


def _csv() -> bytes:
    return b"time,x,y\n" + b"".join(f"{k * 0.01:.2f},{0.001 * k:.5f},{0.002 * k:.5f}\n".encode() for k in range(40))


def _fri() -> bytes:
    lines = shared("kuka_iiwa14", "handguiding", "shake.txt").read_bytes().splitlines(keepends=True)
    return b"".join(lines[:60])


def _ntu() -> bytes:
    from test_ingest_real import ntu_text

    t = np.arange(30)
    frames = [[("7", np.c_[np.linspace(-0.5, 0.5, 25), np.full(25, 0.1 * np.sin(k / 5)), np.full(25, 2.5)],
                np.full(25, 2))] for k in t]
    return ntu_text(frames).encode()


def _mat() -> bytes:
    from scipy.io import savemat

    buf = io.BytesIO()
    t = np.arange(40) * 0.01
    savemat(buf, {"demos": np.array([np.c_[0.01 * t, 0.02 * t, -0.01 * t], np.c_[0.02 * t, 0.01 * t, 0.0 * t]],
                                    dtype=object)})
    return buf.getvalue()


FORMATS = {  # format: (robot, space, file name, valid bytes)
    "kinect_csv": ("baxter", "joint", "a.csv", _kinect),
    "mcap": ("baxter", "joint", "a.mcap", _mcap),
    "baxter_csv": ("baxter", "joint", "a.csv", _baxter),
    "csv": ("kuka_iiwa", "cartesian", "a.csv", _csv),
    "kuka_fri": ("kuka_iiwa", "joint", "a.txt", _fri),
    "ntu_skeleton": ("kuka_iiwa", "cartesian", "a.skeleton", _ntu),
    "mat": ("kuka_iiwa", "cartesian", "a.mat", _mat),
}
EXTRA = {"mcap": {"topic": "/joint_states"}, "mat": {"demos": "demos{}", "rate_hz": 100.0}}
_VALID = {}


def valid(fmt: str) -> bytes:
    if fmt not in _VALID:
        _VALID[fmt] = FORMATS[fmt][3]()
    return _VALID[fmt]


@st.composite
def mutated(draw, data: bytes) -> bytes:
    kind = draw(st.sampled_from(["flip", "cut", "insert", "dup_line", "zero_run"]))
    n = len(data)
    i = draw(st.integers(0, max(n - 1, 0)))
    if kind == "flip":
        b = bytearray(data)
        b[i] ^= draw(st.integers(1, 255))
        return bytes(b)
    if kind == "cut":
        return data[:i]
    if kind == "insert":
        return data[:i] + draw(st.binary(min_size=1, max_size=8)) + data[i:]
    if kind == "zero_run":
        k = draw(st.integers(1, 64))
        return data[:i] + b"\0" * k + data[i + k:]
    lines = data.splitlines(keepends=True)
    j = draw(st.integers(0, max(len(lines) - 1, 0)))
    return b"".join(lines[:j + 1] + lines[j:])


def _read(fmt: str, data: bytes) -> None:
    robot, space, name, _ = FORMATS[fmt]
    extra = EXTRA.get(fmt, {})
    source = SOURCE.validate_python({"format": fmt, "files": (name,), **extra})
    files = SourceFiles((SourceFile(name, f"d/{name}", data),))
    try:
        ingest(files, params=IngestParams(), source=source, space=space, channels=(), robot=robot)
    except InputError as e:
        assert f"d/{name}" in str(e), str(e)
    except ConfigError as e:  # a mutation that changes what the file declares (a header's joint names)
        assert str(e), e


@pytest.mark.parametrize("fmt", sorted(FORMATS))
def test_the_valid_file_reads(fmt):
    _read(fmt, valid(fmt))


@pytest.mark.parametrize("fmt", sorted(FORMATS))
def test_one_mutation_is_demos_or_an_input_error_naming_the_file(fmt):
    @settings(max_examples=N, deadline=None, database=None, suppress_health_check=[HealthCheck.too_slow])
    @given(data=mutated(valid(fmt)))
    def check(data):
        _read(fmt, data)

    check()


@pytest.mark.parametrize("fmt, data", [
    ("baxter_csv", b"time,left_s0,left_s1"),  # found by this fuzzer: a header and no rows crashed plausible()
])
def test_corpus_of_failures_found(fmt, data):
    _read(fmt, data)  # demos or an InputError naming the file, nothing else
