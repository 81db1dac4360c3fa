"""The one conversion between the Y-up sources and the project's Z-up world (DESIGN.md).

DeepMimic's clips, its humanoid URDF and Y-up BVH files all put +Y up; the world puts +Z up.
A proper rotation of +90 deg about x maps one to the other: (x, y, z)_Y-up -> (x, -z, y)_world.
"""

from __future__ import annotations

from scipy.spatial.transform import Rotation

Y_UP_TO_Z_UP = Rotation.from_euler("x", 90.0, degrees=True)
