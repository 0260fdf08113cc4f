"""Normalisation every demo goes through, whatever its format.

1. Time from zero. Time running backwards is an error naming the line or record.
2. Repeated samples - a row identical to the one before it (every channel and tracking state) that
   comes less than half a median step later, as at the start of Baxter's ``greet.dat`` - are removed
   and counted. Two *different* samples at the same time are an error.
3. Dropped frames are kept as gaps, not filled: a step longer than ``gap_factor`` x the median step
   counts ``round(step / median) - 1`` dropped frames.
4. Optionally, still segments at the start and end are trimmed: samples within ``still_tolerance`` of
   the first (last) sample in every channel, keeping the last still sample before motion starts.
"""

from __future__ import annotations

import numpy as np

from contract.errors import InputError
from stages.ingest.tables import RawDemo
from stages.schema import IngestParams
from stages.types import INFERRED, NOT_TRACKED, TRACKED, Demo

#: A demonstration is sampled between these rates: a 1 kHz FRI log and a Kinect's 30 Hz are in, timestamps read
#: in the wrong unit (seconds as 100 ns ticks: 300 MHz) are out.
MIN_RATE_HZ, MAX_RATE_HZ = 0.05, 100_000.0
#: Positions (m) farther than this from the sensor's or the robot's origin are not a demonstration.
MAX_POSITION_M = 50.0
#: Joint values beyond the robot's limits by more than this (rad) are another unit (degrees) or another robot.
JOINT_MARGIN_RAD = 1.0


def plausible(raw: RawDemo, robot: str) -> None:
    """Refuse values no demonstration has, naming the file, the line or record and the channel: joint angles
    far beyond the robot's limits (degrees read as radians), positions tens of metres away (mm read as m)."""
    v = np.asarray(raw.values, dtype=float)
    if not v.size:  # nothing to judge: normalise refuses a demo without samples
        return
    if raw.kind == "joint":
        from stages.robots import joint_limits

        lim = joint_limits(robot)
        for c, name in enumerate(raw.channels):
            if name not in lim:
                continue
            lo, hi = lim[name].lower, lim[name].upper
            over = np.maximum(v[:, c] - hi, lo - v[:, c])
            i = int(np.argmax(over))
            if over[i] > JOINT_MARGIN_RAD:
                raise InputError(f"{raw.source}, {raw.record_label} {raw.records[i]}: {name} = {v[i, c]:g} rad, "
                                 f"{over[i]:.2f} rad beyond {robot}'s limits [{lo:.3f}, {hi:.3f}]: degrees, or "
                                 f"another robot's joint?")
    else:
        for c, (name, unit) in enumerate(zip(raw.channels, raw.units)):
            if unit != "m":
                continue
            i = int(np.argmax(np.abs(v[:, c])))
            if abs(v[i, c]) > MAX_POSITION_M:
                raise InputError(f"{raw.source}, {raw.record_label} {raw.records[i]}: {name} = {v[i, c]:g} m, "
                                 f"farther than {MAX_POSITION_M:g} m from the origin: not a demonstration "
                                 f"(millimetres read as metres? the source's unit key)")


def normalise(raw: RawDemo, params: IngestParams) -> Demo:
    t, v, rec = np.asarray(raw.time, float), np.asarray(raw.values, float), np.asarray(raw.records)
    tr = raw.tracking
    where = lambda i: f"{raw.source}, {raw.record_label} {rec[i]}"  # noqa: E731
    if t.size < params.min_samples:
        raise InputError(f"{raw.source}: {t.size} sample(s); a demonstration needs at least "
                         f"{params.min_samples} (params.ingest.min_samples)")
    dt = np.diff(t)
    back = np.flatnonzero(dt < 0)
    if back.size:
        i = back[0] + 1
        raise InputError(f"{where(i)}: time runs backwards ({t[i]:.6f} s after {t[i - 1]:.6f} s)")
    positive = dt[dt > 0]
    median = float(np.median(positive)) if positive.size else 0.0
    if median > 0 and not MIN_RATE_HZ <= 1.0 / median <= MAX_RATE_HZ:
        raise InputError(f"{raw.source}: samples {median:.3g} s apart ({1.0 / median:.3g} Hz), not a recording rate "
                         f"({MIN_RATE_HZ:g} Hz .. {MAX_RATE_HZ:g} Hz): are the times in another unit? (Kinect v2 "
                         f"times are 100 ns ticks; a time column in ms or s must be declared as such)")

    same = np.all(v[1:] == v[:-1], axis=1)
    if tr is not None:
        same &= np.all(tr[1:] == tr[:-1], axis=1)
    repeat = same & (dt <= 0.5 * median)
    duplicates = 0
    if params.dedup and repeat.any():
        keep = np.concatenate([[True], ~repeat])
        duplicates = int(repeat.sum())
        t, v, rec = t[keep], v[keep], rec[keep]
        tr = tr[keep] if tr is not None else None
        dt = np.diff(t)
    zero = np.flatnonzero(dt <= 0)
    if zero.size:
        i = zero[0] + 1
        what = "a repeat of" if np.all(v[i] == v[i - 1]) else "a different sample at the same time as"
        raise InputError(f"{where(i)}: time does not increase ({t[i]:.6f} s again): {what} "
                         f"{raw.record_label} {rec[i - 1]}")

    trimmed_start = trimmed_end = 0
    if params.trim_still:
        moved = np.any(np.abs(v - v[0]) > params.still_tolerance, axis=1)
        if not moved.any():
            raise InputError(f"{raw.source}: no channel moves more than params.ingest.still_tolerance = "
                             f"{params.still_tolerance} from the first sample; nothing is left after trimming")
        start = max(int(np.argmax(moved)) - 1, 0)
        moved_end = np.any(np.abs(v - v[-1]) > params.still_tolerance, axis=1)
        end = min(len(t) - int(np.argmax(moved_end[::-1])) + 1, len(t))
        trimmed_start, trimmed_end = start, len(t) - end
        t, v, rec = t[start:end], v[start:end], rec[start:end]
        tr = tr[start:end] if tr is not None else None
        if t.size < params.min_samples:
            raise InputError(f"{raw.source}: only {t.size} sample(s) left after trimming still segments")

    t = t - t[0]
    dt = np.diff(t)
    gaps = dt > params.gap_factor * median
    dropped = int(np.sum(np.round(dt[gaps] / median) - 1)) if median > 0 else 0
    stats = {
        "samples": int(t.size),
        "duration_s": round(float(t[-1]), 6),
        "rate_hz": round(1.0 / float(np.median(dt)), 3),
        "dropped_frames": dropped,
        "gaps": int(gaps.sum()),
        "longest_gap_s": round(float(dt.max()), 6),
        "duplicates_removed": duplicates,
        "trimmed_start": trimmed_start,
        "trimmed_end": trimmed_end,
        "first_record": int(rec[0]),
        **raw.stats,
    }
    if tr is not None:
        stats["tracking"] = {"tracked": int((tr == TRACKED).sum()), "inferred": int((tr == INFERRED).sum()),
                             "not_tracked": int((tr == NOT_TRACKED).sum())}
        stats["frames_with_inferred_or_lost_joint"] = int(np.any(tr != TRACKED, axis=1).sum())
    return Demo(name=raw.name, source=raw.source, time=t, values=v,
                tracking=None if tr is None else np.ascontiguousarray(tr, dtype=np.int8), stats=stats)
