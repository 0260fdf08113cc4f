"""joint_angles: time per capture (and so per 1000 frames) of the geometric and the optimisation
retargeting, with their retargeting errors, on every real Kinect capture and on the generated Baxter
obstacle dataset. No peer library retargets a Kinect skeleton to Baxter, so there is no peer row."""

from __future__ import annotations

import tempfile
from pathlib import Path

from bench.harness import Run, case

ROOT = Path(__file__).resolve().parents[1]


def _demos(folder: Path):
    from pipeline.runner import Runner
    from stages.graph import PIPELINE

    r = Runner(PIPELINE, folder, Path(tempfile.mkdtemp(prefix="lfd-bench-")))
    r.run(only="ingest")
    return r.refs["demos"].get()


@case("joint_angles")
def joint_angles_cases(opts):
    from contract.errors import ConfigError, InputError
    from stages import joint_angles
    from stages.schema import JointAnglesParams
    from stages.types import Demonstrations

    sets = {"kinect_labanotation": ROOT / "tests" / "datasets" / "kinect_labanotation",
            "baxter_obstacle (generated)": ROOT / "datasets" / "baxter_obstacle"}
    for label, folder in sets.items():
        if not (folder / "dataset.toml").exists():
            continue
        try:
            demos = _demos(folder)
        except (ConfigError, InputError) as e:  # ../shared/data absent on a user's clone
            print(f"  skipped {label}: {e}")
            continue
        for d in demos.demos:
            one = Demonstrations(demos.kind, demos.channels, demos.units, (d,), demos.joints)
            for method in ("geometric", "optimise"):
                p = JointAnglesParams(method=method, compare=False)
                _, m = joint_angles.run(one, params=p, space="joint", robot="baxter")
                s = m["summary"]
                extra = {"frames": s["frames"], "frames_bridged": s["frames_bridged"],
                         "frames_clamped": s["frames_clamped"],
                         "upper_arm_median_deg": s["retargeting_error"][method]["upper_arm"]["median_deg"],
                         "upper_arm_p95_deg": s["retargeting_error"][method]["upper_arm"]["p95_deg"],
                         "forearm_median_deg": s["retargeting_error"][method]["forearm"]["median_deg"],
                         "forearm_p95_deg": s["retargeting_error"][method]["forearm"]["p95_deg"]}
                yield Run(f"joint_angles_{label.split()[0]}_{d.name}", method,
                          lambda one=one, p=p: joint_angles.run(one, params=p, space="joint", robot="baxter"),
                          n=s["frames"], d=7, repeat=3, memory=False, extra=extra)
