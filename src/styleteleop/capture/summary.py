"""What `styleteleop inspect` says about a recording: counts, rate, the operator, gaps."""

from __future__ import annotations

from typing import Any

import numpy as np

from styleteleop.capture.frame import Recording
from styleteleop.capture.joints import REQUIRED_JOINTS, Joint
from styleteleop.capture.virtual_body import HEAD_JOINT_HEIGHT_PER_STATURE

# The head is highest when the person stands upright; a high percentile of its height over
# the recording ignores squats, bows and single noisy frames.
STANDING_HEAD_PERCENTILE = 90.0


def estimate_stature_m(recording: Recording) -> float:
    """Operator stature [m] from the standing height of the HEAD joint above the floor (z = 0).

    The Azure HEAD joint sits at about ear level, `HEAD_JOINT_HEIGHT_PER_STATURE` of stature.
    Returns NaN when the head is never tracked.
    """
    head_heights_m = recording.positions_m()[:, Joint.HEAD, 2]
    head_heights_m = head_heights_m[np.isfinite(head_heights_m)]
    if head_heights_m.size == 0:
        return float("nan")
    standing_head_m = np.percentile(head_heights_m, STANDING_HEAD_PERCENTILE)
    return float(standing_head_m / HEAD_JOINT_HEIGHT_PER_STATURE)


def operator_stature(recording: Recording) -> tuple[float, str]:
    """(stature [m], how it was found): what the source knows, else the standing head.

    A clip's virtual operator has its stature in its metadata (and a file recorded from
    one keeps it in its ``styleteleop`` key); the BVH reader estimates it
    from the leg bones (mocap skeletons put their head joint anywhere from the skull base to
    its centre); a depth camera's HEAD joint is at ear level, so the head height is used.
    """
    metadata = recording.metadata
    if metadata.get("operator_height_m"):
        return float(metadata["operator_height_m"]), "given by the source"
    if metadata.get("stature_from_leg_length_m"):
        return float(metadata["stature_from_leg_length_m"]), "from the leg bones"
    return estimate_stature_m(recording), "from the standing head"


def summarize_recording(recording: Recording) -> dict[str, Any]:
    """A JSON-serialisable summary: frames, rate, duration, bodies, stature, missing joints."""
    positions_m = recording.positions_m()
    untracked = ~np.isfinite(positions_m).all(axis=2)  # (frames, joints)
    missing_fraction = untracked.mean(axis=0)
    frame_count = len(recording.frames)
    stature_m, stature_method = operator_stature(recording)
    return {
        "source": recording.source,
        "format": recording.format,
        "frames": frame_count,
        "rate_hz": round(recording.rate_hz, 3),
        "duration_s": round(recording.duration_s, 4),
        "bodies": list(recording.body_ids),
        "body_id": recording.body_id,
        "operator_height_m": round(stature_m, 3),
        "operator_height_method": stature_method,
        "has_orientations": any(f.orientations_in_world_xyzw is not None for f in recording.frames),
        "joints_never_tracked": [Joint(j).name for j in np.flatnonzero(missing_fraction == 1.0)],
        "joints_sometimes_missing": {
            Joint(j).name: round(float(missing_fraction[j]), 4)
            for j in np.flatnonzero((missing_fraction > 0) & (missing_fraction < 1.0))
        },
        "frames_with_missing_required_joints": int(
            untracked[:, list(REQUIRED_JOINTS)].any(axis=1).sum()
        ),
        "metadata": recording.metadata,
    }


def format_summary(summary: dict[str, Any]) -> str:
    """The summary as a few aligned lines for a terminal."""
    missing = summary["joints_sometimes_missing"]
    rows = [
        ("source", summary["source"]),
        ("format", summary["format"]),
        ("frames", summary["frames"]),
        ("rate", f"{summary['rate_hz']:.2f} Hz"),
        ("duration", f"{summary['duration_s']:.2f} s"),
        ("bodies", ", ".join(map(str, summary["bodies"])) or "1"),
        ("followed body", summary["body_id"] if summary["body_id"] is not None else "-"),
        (
            "operator height",
            f"{summary['operator_height_m']:.3f} m ({summary['operator_height_method']})",
        ),
        ("orientations", "yes" if summary["has_orientations"] else "no (positions only)"),
        ("never tracked", ", ".join(summary["joints_never_tracked"]) or "-"),
        (
            "sometimes missing",
            ", ".join(f"{name} {100 * frac:.1f}%" for name, frac in missing.items()) or "-",
        ),
        ("frames missing a body joint", summary["frames_with_missing_required_joints"]),
    ]
    width = max(len(name) for name, _ in rows)
    return "\n".join(f"{name:<{width}}  {value}" for name, value in rows)
