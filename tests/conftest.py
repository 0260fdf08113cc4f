"""Shared fixtures. Tests that read ``../shared/data`` skip when it is absent (a user's clone), and fail
instead under CI (``CI=true``), where it must be there."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
SHARED = ROOT.parent / "shared" / "data"
TEST_DATASETS = ROOT / "tests" / "datasets"


def shared(*parts: str) -> Path:
    """Path of a real recording under ../shared/data; skip (or fail under CI) when it is absent."""
    p = SHARED.joinpath(*parts)
    if not p.exists():
        if os.environ.get("CI", "").lower() == "true":
            pytest.fail(f"{p} is missing: CI must run with ../shared/data beside the project")
        pytest.skip(f"real recordings not available ({p} is absent; they live in ../shared/data)")
    return p


@pytest.fixture
def run_lfd(tmp_path):
    """Run the CLI as a user does (a subprocess), return (exit code, stdout, stderr)."""

    def run(*args: str, cwd: Path | None = None):
        exe = Path(sys.executable).with_name("lfd")
        cmd = [str(exe)] if exe.exists() else [sys.executable, "-m", "pipeline"]
        p = subprocess.run(cmd + [str(a) for a in args], capture_output=True, text=True, cwd=cwd or ROOT,
                           timeout=600)
        return p.returncode, p.stdout, p.stderr

    return run


#: LASA's Line drawn by the iiwa on an A4 sheet, small K, one scenario that must succeed: the fast dataset the
#: end-to-end tests build on (top-level keys go before it).
LASA_LINE = '''robot = "kuka_iiwa"
space = "cartesian"
[source]
format = "lasa"
shape = "Line"
[plane]
origin = [0.55, 0.0, 0.20]
x_axis = [0.0, 1.0, 0.0]
scale = "fit"
[params.bic_select]
k_max = 3
[params.gmm_gmr]
n_components = 5
[[scenarios]]
name = "reproduce"
expect = "success"
'''


def write_dataset(folder: Path, toml: str, files: dict[str, bytes | str] | None = None) -> Path:
    """A dataset folder with ``dataset.toml`` and the given raw files."""
    folder.mkdir(parents=True, exist_ok=True)
    (folder / "dataset.toml").write_text(toml)
    for name, data in (files or {}).items():
        p = folder / name
        p.parent.mkdir(parents=True, exist_ok=True)
        p.write_bytes(data.encode() if isinstance(data, str) else data)
    return folder


def copy_dataset(name: str, dest: Path) -> Path:
    """A copy of a test dataset folder whose relative paths to ../shared/data are made absolute."""
    src = TEST_DATASETS / name
    out = dest / name
    shutil.copytree(src, out)
    toml = (out / "dataset.toml").read_text().replace("../../../../shared/data", str(SHARED))
    (out / "dataset.toml").write_text(toml)
    return out
