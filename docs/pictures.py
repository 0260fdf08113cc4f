"""Regenerate the README's pictures (`make pictures`): each is `lfd preview` of a shipped dataset's stage
recording (the real viewer, headless), halved to 1400 x 900. Run from the project folder."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

from PIL import Image

PICTURES = {  # docs/<name>.png: (dataset folder, stage)
    "lasa_sine_ingest": ("datasets/lasa_sine", "ingest"),
    "lasa_sine_dtw_align": ("datasets/lasa_sine", "dtw_align"),
    "lasa_sine_bic_select": ("datasets/lasa_sine", "bic_select"),
    "lasa_sine_gmm_gmr": ("datasets/lasa_sine", "gmm_gmr"),
    "lasa_sine_dmp": ("datasets/lasa_sine", "dmp"),
    "lasa_sine_playback": ("datasets/lasa_sine", "playback"),
    "baxter_obstacle_playback": ("datasets/baxter_obstacle", "playback"),
    "baxter_obstacle_dmp": ("datasets/baxter_obstacle", "dmp"),
    "joint_angles": ("datasets/baxter_obstacle", "joint_angles"),
    "kinect_ingest": ("tests/datasets/kinect_labanotation", "ingest"),
}


def main(out: Path) -> None:
    lfd = str(Path(sys.executable).with_name("lfd"))
    folders = sorted({d for d, _ in PICTURES.values()})
    subprocess.run([lfd, "run", *folders, "--out", str(out)], check=True)
    for name, (folder, stage) in PICTURES.items():
        subprocess.run([lfd, "preview", folder, "--out", str(out), "--stage", stage], check=True)
        png = out / Path(folder).name / stage / "preview.png"
        img = Image.open(png)
        img.resize((img.width // 2, img.height // 2), Image.LANCZOS).save(Path("docs") / f"{name}.png", optimize=True)
        print(f"docs/{name}.png <- {png}")


if __name__ == "__main__":
    main(Path(sys.argv[1] if len(sys.argv) > 1 else "outputs"))
