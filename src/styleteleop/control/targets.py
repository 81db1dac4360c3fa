"""What the controller consumes from the motion stage (§5): desired pose and balance targets."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from styleteleop.motion.stance import StanceState


@dataclass(frozen=True)
class HumanLipm:
    """The operator's LIPM quantities eq 21-23 need (already in the world's horizontal axes).

    ``com_minus_cop_horizontal_m`` is p_CH - p_aH (horizontal, [m], z ignored) and
    ``com_height_m`` is h_H, the operator's COM height above the stance ankle.
    """

    com_minus_cop_horizontal_m: np.ndarray
    com_height_m: float

    def __post_init__(self) -> None:
        if not self.com_height_m > 0:
            raise ValueError(f"HumanLipm.com_height_m must be > 0, got {self.com_height_m}")


@dataclass(frozen=True)
class ControlTargets:
    """The frozen input of one control tick.

    Joint positions as in CharacterState: quaternion xyzw child-relative-to-parent for
    spherical joints, angle [rad] for revolute ones; joints not named keep their current
    position as the target. ``human`` is None when no operator model is available (then the
    LIPM synchronising force, eq 21-23, is zero).
    """

    joint_positions: Mapping[str, np.ndarray]
    root_orientation_in_world_xyzw: np.ndarray
    com_position_in_world_m: np.ndarray
    com_velocity_in_world_m_per_s: np.ndarray
    stance: StanceState
    human: HumanLipm | None = None
    # Extra torques [N m, world] each named stance ankle puts on its foot (the walker's
    # centre-of-pressure feedback, `motion.walker_legs.ankle_cop_torque_on_foot_in_world_nm`);
    # None: none.
    stance_ankle_torques_in_world_nm: Mapping[str, np.ndarray] | None = None
    # How many of the operator's single stances in a row were a steady walk's
    # (`motion.walker_legs.SteadyOperatorSteps`).
    steady_operator_steps: int = 0
