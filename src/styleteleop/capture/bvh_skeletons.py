"""Which BVH joint is which Azure Kinect joint: the alias table and the rules that apply it.

BVH files name their joints after the tool that made them. The table below lists, for each
Azure joint, the names it goes by in common skeletons, most specific first:

- CMU / cgspeed: Hips, LowerBack, Spine, Spine1, Neck, Neck1, Head, LeftShoulder, LeftArm,
  LeftForeArm, LeftHand, LeftHandIndex1, LHipJoint, LeftUpLeg, LeftLeg, LeftFoot, LeftToeBase
- Bandai Namco: Hips, Spine, Chest, Neck, Head, Shoulder_L, UpperArm_L, LowerArm_L, Hand_L,
  UpperLeg_L, LowerLeg_L, Foot_L, Toes_L
- DAZ / Poser: hip, abdomen, chest, neck, head, lCollar, lShldr, lForeArm, lHand, lMid1, lThigh,
  lShin, lFoot, lToe
- ASF style: root, lowerback, upperback, thorax, lowerneck, upperneck, head, lclavicle, lhumerus,
  lradius, lwrist, lhand, lfemur, ltibia, lfoot, ltoes
- Mixamo: mixamorig:Hips, Spine, Spine1, Spine2, Neck, Head, LeftShoulder, LeftArm, LeftForeArm,
  LeftHand, LeftHandMiddle1, LeftUpLeg, LeftLeg, LeftFoot, LeftToeBase
- 3ds Max Biped (Bip01 Pelvis, Bip01 L Thigh, Bip01 L Calf...) and MotionBuilder (Character1_)

Names are compared after `normalised_joint_name` (case, separators and tool prefixes removed);
sided names are the base name with a side prefix or suffix (``left``/``l``, ``right``/``r``).

Rules, in order:
1. Azure joints are resolved in `RESOLUTION_ORDER`; each takes the first alias that names a BVH
   joint not already taken and not sitting (in the rest pose) on a joint already mapped. That
   second condition skips the zero-length helper joints many skeletons have (CMU LowerBack at
   the hips, CMU Neck/LeftShoulder at Spine1), which would otherwise give zero-length bones.
   Shoulders are resolved before clavicles and wrists before hands, because ``shoulder`` and
   ``hand`` mean the clavicle and the wrist in some skeletons and not in others.
2. Joints left over may be derived (`DERIVATIONS`): SPINE_NAVEL as the midpoint of PELVIS and
   SPINE_CHEST (skeletons with one spine bone, or CMU), CLAVICLE as the midpoint of NECK and
   SHOULDER, FOOT as the End Site of the ankle joint (skeletons without toes).
3. Hand tips, thumbs and the face (nose, eyes, ears) have no source in body mocap: untracked.
"""

from __future__ import annotations

import re
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from styleteleop.capture.joints import Joint

# Base names (normalised, no side) per joint, most specific first.
_CENTRE_ALIASES: dict[Joint, tuple[str, ...]] = {
    Joint.PELVIS: ("hips", "hip", "pelvis", "root"),
    Joint.HEAD: ("head",),
    Joint.NECK: ("neck", "lowerneck", "neck1", "upperneck"),
    Joint.SPINE_CHEST: ("chest", "thorax", "spine2", "upperchest", "spine1", "upperback", "spine"),
    Joint.SPINE_NAVEL: ("abdomen", "spine1", "upperback", "lowerback", "spine"),
}

# Per side; the same base names serve left and right.
_SIDED_ALIASES: dict[str, tuple[str, ...]] = {
    "HIP": ("upleg", "upperleg", "thigh", "femur", "hip"),
    "KNEE": ("leg", "lowerleg", "shin", "tibia", "calf", "knee"),
    "ANKLE": ("foot", "ankle"),
    "FOOT": ("toebase", "toes", "toe", "toe0", "ball"),
    "SHOULDER": ("upperarm", "arm", "shldr", "humerus", "shoulder"),
    "ELBOW": ("forearm", "lowerarm", "radius", "elbow"),
    "WRIST": ("wrist", "hand"),
    "HAND": ("hand", "handmiddle1", "middle1", "mid1", "handindex1", "index1"),
    "CLAVICLE": ("clavicle", "collar", "shoulder"),
}

_SIDE_AFFIXES: dict[str, tuple[str, ...]] = {"LEFT": ("left", "l"), "RIGHT": ("right", "r")}

# Prefixes tools put in front of every joint name, once separators are removed.
_TOOL_PREFIX = re.compile(r"^(mixamorig\d*|bip0*1|character\d*|joint)")


def _sided(part: str, side: str) -> Joint:
    return Joint[f"{part}_{side}"]


def _alias_table() -> dict[Joint, tuple[str, ...]]:
    table = dict(_CENTRE_ALIASES)
    for part, bases in _SIDED_ALIASES.items():
        for side, affixes in _SIDE_AFFIXES.items():
            table[_sided(part, side)] = tuple(
                name
                for base in bases
                for name in (*(a + base for a in affixes), *(base + a for a in affixes))
            )
    return table


ALIASES: dict[Joint, tuple[str, ...]] = _alias_table()

RESOLUTION_ORDER: tuple[Joint, ...] = (
    Joint.PELVIS,
    Joint.HEAD,
    Joint.NECK,
    Joint.SPINE_CHEST,
    Joint.SPINE_NAVEL,
) + tuple(
    _sided(part, side)
    for side in _SIDE_AFFIXES
    for part in ("HIP", "KNEE", "ANKLE", "FOOT", "SHOULDER", "ELBOW", "WRIST", "HAND", "CLAVICLE")
)


@dataclass(frozen=True)
class Derivation:
    """A joint computed from others when the skeleton has no joint for it.

    Attributes:
        kind: ``midpoint`` (of `sources`) or ``end_site`` (the End Site of `sources[0]`'s joint).
        sources: the Azure joints it is computed from.
        orientation_from: the mapped joints whose orientations it takes (two: their halfway
            rotation), since a derived point moves rigidly with them.
    """

    kind: str
    sources: tuple[Joint, ...]
    orientation_from: tuple[Joint, ...]

    def describe(self) -> str:
        names = " and ".join(joint.name for joint in self.sources)
        return f"midpoint of {names}" if self.kind == "midpoint" else f"End Site of {names}"


DERIVATIONS: dict[Joint, Derivation] = {
    Joint.SPINE_NAVEL: Derivation(
        "midpoint", (Joint.PELVIS, Joint.SPINE_CHEST), (Joint.PELVIS, Joint.SPINE_CHEST)
    ),
    **{
        _sided("CLAVICLE", side): Derivation(
            "midpoint", (Joint.NECK, _sided("SHOULDER", side)), (Joint.SPINE_CHEST,)
        )
        for side in _SIDE_AFFIXES
    },
    **{
        _sided("FOOT", side): Derivation(
            "end_site", (_sided("ANKLE", side),), (_sided("ANKLE", side),)
        )
        for side in _SIDE_AFFIXES
    },
}


def normalised_joint_name(name: str) -> str:
    """A joint name reduced for matching: no namespace, tool prefix, case or separators.

    ``mixamorig:LeftUpLeg`` -> ``leftupleg``; ``UpperLeg_L`` -> ``upperlegl``;
    ``Bip01 L Thigh`` -> ``lthigh``.
    """
    key = re.sub(r"[^a-z0-9]", "", name.rsplit(":", 1)[-1].lower())
    return _TOOL_PREFIX.sub("", key)


@dataclass(frozen=True)
class JointMapping:
    """Result of mapping a BVH skeleton onto the Azure joints.

    Attributes:
        mapped: Azure joint -> index of the BVH joint that is it.
        derived: Azure joint -> how it is computed (only joints not in `mapped`).
        missing_required: required Azure joints neither mapped nor derivable.
    """

    mapped: dict[Joint, int]
    derived: dict[Joint, Derivation]
    missing_required: tuple[Joint, ...]


def map_skeleton(
    names: Sequence[str],
    rest_positions: np.ndarray,
    end_site_joints: Sequence[int],
    required: Sequence[Joint],
    coincident_distance: float,
) -> JointMapping:
    """Map BVH joints onto Azure joints through `ALIASES` and `DERIVATIONS` (rules in module doc).

    Args:
        names: BVH joint names, file order.
        rest_positions: (joints, 3) rest-pose positions, file units (any frame works).
        end_site_joints: indices of BVH joints that end in a non-zero End Site.
        required: the Azure joints that must be mapped or derived.
        coincident_distance: rest-pose distance [file units] under which two joints coincide.
    """
    index_by_key: dict[str, int] = {}
    for index, name in enumerate(names):
        index_by_key.setdefault(normalised_joint_name(name), index)
    mapped: dict[Joint, int] = {}
    for joint in RESOLUTION_ORDER:
        for alias in ALIASES[joint]:
            index = index_by_key.get(alias)
            if index is None or index in mapped.values():
                continue
            distances = [
                np.linalg.norm(rest_positions[index] - rest_positions[other])
                for other in mapped.values()
            ]
            if all(distance > coincident_distance for distance in distances):
                mapped[joint] = index
                break
    derived: dict[Joint, Derivation] = {}
    for joint, derivation in DERIVATIONS.items():
        if joint in mapped or not all(source in mapped for source in derivation.sources):
            continue
        if derivation.kind == "end_site" and mapped[derivation.sources[0]] not in end_site_joints:
            continue
        derived[joint] = derivation
    missing = tuple(joint for joint in required if joint not in mapped and joint not in derived)
    return JointMapping(mapped, derived, missing)
