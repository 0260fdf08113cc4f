"""Stage ``ingest``: the raw files of a dataset (or a LASA shape) -> normalised demonstrations.

Each format has a reader (``stages.ingest.readers``, ``stages.ingest.mcap_io``); every demo then goes
through ``stages.ingest.normalise`` (time from zero, repeats removed, gaps counted, optional trimming).
"""

from __future__ import annotations

import numpy as np

from contract.context import track
from contract.errors import InputError
from contract.sources import SourceFiles
from stages.ingest import readers
from stages.ingest.normalise import normalise, plausible
from stages.schema import SKELETON_FORMATS, IngestParams, Source
from stages.types import Demonstrations


def read_demos(files: SourceFiles, source: Source, space: str, channels: tuple[str, ...]):
    """Every raw demo of a dataset, as read (before normalisation), by its format's reader."""
    for f in files.files:
        readers.check_format(f.display, f.data, source.format)
    out = readers.READERS[source.format](files, source, channels, space)
    if channels and source.format in SKELETON_FORMATS:
        out = [readers.select_skeleton_channels(r, channels) for r in out]
    names = [d.name for d in out]
    dup = sorted({n for n in names if names.count(n) > 1})
    if dup:
        clash = [d.source for d in out if d.name == dup[0]]
        raise InputError(f"{clash[0]} and {clash[1]}: both give the demo name '{dup[0]}' (a demo is named by its "
                         f"file's stem, and names must be unique): rename one, or narrow source.files")
    return out


def joint_limit_report(demos: Demonstrations, robot: str) -> dict:
    """Samples outside the robot's URDF joint limits, per joint channel (joint-space data only). Data
    naming no joint of the robot at all is an error: the dataset names the wrong robot."""
    from stages.robots import joint_limits

    if demos.kind != "joint":
        return {}
    lim = joint_limits(robot)
    known = [c for c in demos.channels if c in lim]
    if not known:
        raise InputError(f"{demos.demos[0].source}: none of the channels {list(demos.channels)} is a joint of "
                         f"robot '{robot}' (dataset key 'robot'); its joints: {sorted(lim)}")
    out = {}
    for c in known:
        i = demos.channels.index(c)
        lo, hi = lim[c].lower, lim[c].upper
        out[c] = int(sum(int(np.sum((d.values[:, i] < lo) | (d.values[:, i] > hi))) for d in demos.demos))
    return out


def run(files: SourceFiles, *, params: IngestParams, source: Source, space: str, channels: tuple[str, ...],
        robot: str = "kuka_iiwa", ctx=None):
    """Read and normalise every demo.

    Returns
    -------
    outputs : {"demos": Demonstrations}
    metrics : per-demo statistics (samples, rate, duration, dropped frames, duplicates removed, trimmed
        samples, tracking-state counts) and a summary.
    """
    raws = read_demos(files, source, space, channels)
    first = raws[0]
    for r in raws[1:]:
        if r.channels != first.channels:
            raise InputError(f"{r.source}: channels {list(r.channels)} differ from {first.source}'s "
                             f"{list(first.channels)}; name the channels to keep with the dataset key 'channels'")
    for r in raws:
        plausible(r, robot)
    demos = tuple(normalise(r, params) for r in track(ctx, raws, "normalising demos"))
    out = Demonstrations(kind=first.kind, channels=first.channels, units=first.units, demos=demos,
                         joints=first.joints)
    per_demo = [{"name": d.name, "source": d.source, **d.stats} for d in demos]
    summary = {
        "demos": len(demos),
        "kind": out.kind,
        "channels": len(out.channels),
        "samples": sum(d.n_samples for d in demos),
        "dropped_frames": sum(d.stats["dropped_frames"] for d in demos),
        "duplicates_removed": sum(d.stats["duplicates_removed"] for d in demos),
        "trimmed": sum(d.stats["trimmed_start"] + d.stats["trimmed_end"] for d in demos),
    }
    limits = joint_limit_report(out, robot)
    if limits:
        summary["samples_outside_joint_limits"] = sum(limits.values())
    return {"demos": out}, {"summary": summary, "demos": per_demo, "joint_limit_violations": limits}
