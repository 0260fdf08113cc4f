"""MATLAB .mat files: the two real layouts in ../shared/data end to end, round trips of the layouts a
user meets (struct array, cell array, either orientation), the errors a bad path or file gives, and a
misdeclared format named from its magic bytes."""

from __future__ import annotations

import io
import re

import numpy as np
import pytest
import scipy.io as sio
from conftest import TEST_DATASETS, shared, write_dataset
from typer.testing import CliRunner

from contract.errors import InputError
from pipeline.cli import app
from stages.ingest.mat_io import read_mat
from stages.schema import MatSource


def mat_bytes(**variables) -> bytes:
    buf = io.BytesIO()
    sio.savemat(buf, variables)
    return buf.getvalue()


def cell(*arrays) -> np.ndarray:
    """A MATLAB cell array of the given matrices (np.array of a list would stack them)."""
    c = np.empty((1, len(arrays)), dtype=object)
    for k, a in enumerate(arrays):
        c[0, k] = a
    return c


def src(**kw) -> MatSource:
    return MatSource(format="mat", files=("a.mat",), **kw)


def test_rail_struct_array_reads_every_demo_with_its_time():
    path = shared("trajectories_3d", "rail", "subject_2_picking.mat")
    raw = sio.loadmat(path, simplify_cells=True)["demos"]
    demos = read_mat("rail.mat", "rail", path.read_bytes(), src(demos="demos{}.pos", time="demos{}.time"), (),
                     "cartesian")
    assert len(demos) == 6 and [d.name for d in demos] == [f"rail_{k}" for k in range(1, 7)]
    for d, r in zip(demos, raw):
        np.testing.assert_array_equal(d.values, r["pos"].T)  # 3 x 1000 in the file: channels x samples
        np.testing.assert_array_equal(d.time, r["time"])
        assert d.channels == ("x", "y", "z") and d.units == ("m",) * 3
    assert demos[2].source == "rail.mat:demos{3}.pos"


def test_tlgc_cell_array_with_a_rate():
    path = shared("trajectories_3d", "tlgc", "reaching1.mat")
    cells = sio.loadmat(path, simplify_cells=True)["smoothData"]
    demos = read_mat("r.mat", "r", path.read_bytes(), src(demos="smoothData{}", rate_hz=100.0), (), "cartesian")
    assert len(demos) == len(cells) == 4
    np.testing.assert_array_equal(demos[0].values, cells[0])
    np.testing.assert_allclose(demos[0].time, np.arange(1500) / 100.0)


@pytest.mark.parametrize("name", ["rail_picking", "tlgc_reaching"])
def test_lfd_run_reads_both_real_layouts(tmp_path, name):
    r = CliRunner().invoke(app, ["run", str(TEST_DATASETS / name), "--out", str(tmp_path)])
    assert r.exit_code == 0, r.stderr
    assert (tmp_path / name / "dmp" / "manifest.json").is_file()


@pytest.mark.parametrize("layout", ["samples_x_channels", "channels_x_samples"])
def test_round_trip_of_a_struct_array_either_way_round(layout):
    rng = np.random.default_rng(0)
    xs = [rng.normal(size=(n, 2)) for n in (50, 80)]
    arr = [x if layout == "samples_x_channels" else x.T for x in xs]
    data = mat_bytes(d=np.array([{"p": a, "t": np.arange(len(x)) * 0.01} for a, x in zip(arr, xs)], dtype=object))
    demos = read_mat("f.mat", "f", data, src(demos="d{}.p", time="d{}.t", columns=("a", "b")), ("b",), "joint")
    assert [d.values.shape for d in demos] == [(50, 1), (80, 1)]
    for d, x in zip(demos, xs):
        np.testing.assert_array_equal(d.values[:, 0], x[:, 1])
        assert d.channels == ("b",)


def test_units_are_converted():
    data = mat_bytes(c=cell(np.ones((20, 3))))
    (d,) = read_mat("f.mat", "f", data, src(demos="c{}", rate_hz=10.0, unit="mm"), (), "cartesian")
    np.testing.assert_allclose(d.values, 1e-3)


@pytest.mark.parametrize("data,kw,pattern", [
    (mat_bytes(demos=np.zeros((3, 3))), dict(demos="demo{}.pos", rate_hz=10.0),
     r"f\.mat: dataset key source\.demos = 'demo\{\}\.pos': no 'demo' in the file; there: \['demos'\]"),
    (mat_bytes(demos=np.array([{"pos": np.zeros((5, 50))}], dtype=object)), dict(demos="demos{}.p", rate_hz=1.0),
     r"no 'p' in demos\{1\}; there: \['pos'\]"),
    (mat_bytes(c=cell(np.zeros((5, 6)))), dict(demos="c{}", rate_hz=1.0),
     r"c\{1\}: a 5 x 6 matrix; cannot tell samples from channels: set source\.layout"),
    (mat_bytes(d=np.array([{"p": np.zeros((40, 2)), "t": np.arange(39.0)}], dtype=object)),
     dict(demos="d{}.p", time="d{}.t"), r"d\{1\}\.t has 39 times and d\{1\}\.p 40 samples"),
    (mat_bytes(c=cell("text")), dict(demos="c{}", rate_hz=1.0), r"c\{1\}: expected a numeric matrix"),
    (b"\x89HDF\r\n\x1a\n" + bytes(600), dict(demos="c{}", rate_hz=1.0), r"a MAT 7\.3 file \(HDF5\).*-v7"),
    (mat_bytes(c=np.ones((30, 2)))[:200], dict(demos="c{}", rate_hz=1.0), r"f\.mat: not a readable MAT 5 file"),
])
def test_bad_mat_files_name_the_file_and_the_path(data, kw, pattern):
    with pytest.raises(InputError, match=pattern):
        read_mat("f.mat", "f", data, src(**kw), (), "cartesian")


def _invoke(folder, out):
    r = CliRunner().invoke(app, ["run", str(folder), "--out", str(out)])
    return r.exit_code, r.stderr


def test_a_clock_is_required_once(tmp_path):
    toml = ('robot = "kuka_iiwa"\nspace = "cartesian"\n[source]\nformat = "mat"\nfiles = ["a.mat"]\n'
            'demos = "c{}"\n')
    code, err = _invoke(write_dataset(tmp_path / "d", toml, {"a.mat": mat_bytes(c=np.ones((9, 2)))}), tmp_path / "o")
    assert code == 2 and re.search(r"dataset\.toml:3: key 'source': give time .* or rate_hz", err), err


@pytest.mark.parametrize("declared,data,looks", [
    ("csv", mat_bytes(c=np.ones((9, 2))), r'a MATLAB MAT 5 file: set source\.format = "mat"'),
    ("baxter_csv", b"\x89MCAP0\r\n" + bytes(64), r'an MCAP file: set source\.format = "mcap"'),
    ("mcap", b"#ROSBAG V2.0\n" + bytes(64), r'a ROS 1 bag: set source\.format = "rosbag"'),
    ("kuka_fri", b"SQLite format 3\x00" + bytes(64), r'an SQLite database \(a rosbag2 \.db3\?\): set .*"rosbag"'),
])
def test_a_misdeclared_format_is_named_from_its_bytes(tmp_path, declared, data, looks):
    extra = {"csv": "", "baxter_csv": "", "kuka_fri": "", "mcap": 'topic = "/x"\n'}[declared]
    space = "cartesian" if declared == "csv" else "joint"
    toml = (f'robot = "kuka_iiwa"\nspace = "{space}"\n[source]\nformat = "{declared}"\nfiles = ["a.bin"]\n'
            + extra)
    code, err = _invoke(write_dataset(tmp_path / "d", toml, {"a.bin": data}), tmp_path / "o")
    assert code == 2, err
    assert re.search(rf'a\.bin: declared as source\.format = "{declared}", but its first bytes say it is {looks}',
                     err), err
