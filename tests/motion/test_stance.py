"""Section 5.1: the operator's annotation and the character's FSM on scripted foot heights."""

from __future__ import annotations

import numpy as np
import pytest

from styleteleop.motion.stance import (
    StanceConfig,
    StanceState,
    StanceStateMachine,
    operator_stance_state,
    operator_stance_state_with_hysteresis,
)

DS, LS, RS = StanceState.DOUBLE_STANCE, StanceState.LEFT_STANCE, StanceState.RIGHT_STANCE
DT_S = 1.0 / 133.0
CONFIG = StanceConfig(height_threshold_m=0.05, hysteresis_m=0.01, max_reference_hold_s=0.1)
# Operator foot heights (left, right) [m] for each operator state.
OPERATOR = {DS: (0.02, 0.03), LS: (0.02, 0.20), RS: (0.20, 0.02)}
BOTH_DOWN, LEFT_UP, RIGHT_UP = (True, True), (False, True), (True, False)


def run(machine: StanceStateMachine, operator: StanceState, contacts: tuple[bool, bool]):
    return machine.update(*OPERATOR[operator], *contacts)


def test_operator_annotation_follows_the_paper():
    assert operator_stance_state(0.10, 0.06, 0.05) is DS  # within the threshold
    assert operator_stance_state(0.12, 0.06, 0.05) is RS  # left higher: right foot down
    assert operator_stance_state(0.06, 0.12, 0.05) is LS
    assert operator_stance_state(0.125, 0.0625, 0.0625) is DS  # exactly at the threshold


def test_hysteresis_holds_single_stance_until_below_threshold_minus_band():
    assert operator_stance_state_with_hysteresis(0.045, 0.0, DS, CONFIG) is DS
    assert operator_stance_state_with_hysteresis(0.045, 0.0, RS, CONFIG) is RS
    assert operator_stance_state_with_hysteresis(0.035, 0.0, RS, CONFIG) is DS
    assert operator_stance_state_with_hysteresis(0.0, 0.045, LS, CONFIG) is LS
    assert operator_stance_state_with_hysteresis(0.0, 0.06, RS, CONFIG) is LS  # crossed over


def test_normal_step_follows_the_operator_without_holding():
    machine = StanceStateMachine(CONFIG, DT_S)
    assert run(machine, DS, BOTH_DOWN) is DS
    assert run(machine, RS, BOTH_DOWN) is RS  # lift-off: left foot still down, not a landing
    assert run(machine, RS, LEFT_UP) is RS
    assert run(machine, RS, LEFT_UP) is RS
    assert run(machine, DS, BOTH_DOWN) is DS  # both land on the same tick
    assert not machine.holding_reference


def test_early_contact_goes_to_double_stance_and_waits_for_a_new_operator_stance():
    machine = StanceStateMachine(CONFIG, DT_S)
    run(machine, RS, BOTH_DOWN)
    run(machine, RS, LEFT_UP)
    assert run(machine, RS, BOTH_DOWN) is DS  # the character's left foot landed early
    assert run(machine, RS, LEFT_UP) is DS  # no re-lift while the operator is still in RS
    assert run(machine, DS, BOTH_DOWN) is DS
    assert run(machine, LS, BOTH_DOWN) is LS  # a new operator stance is followed at once


def test_late_contact_holds_the_reference_until_the_foot_lands():
    machine = StanceStateMachine(CONFIG, DT_S)
    run(machine, LS, BOTH_DOWN)
    run(machine, LS, RIGHT_UP)
    for tick in range(1, 6):
        assert run(machine, DS, RIGHT_UP) is LS
        assert machine.holding_reference
        assert machine.reference_hold_s == pytest.approx(tick * DT_S)
    assert run(machine, DS, BOTH_DOWN) is DS
    assert not machine.holding_reference and machine.reference_hold_s == 0.0
    assert not machine.released_by_timeout


def test_late_contact_released_after_max_hold():
    machine = StanceStateMachine(CONFIG, DT_S)
    run(machine, LS, BOTH_DOWN)
    run(machine, LS, RIGHT_UP)
    # 0.1 s at 133 Hz: 13 ticks (0.0977 s) still hold, the 14th (0.105 s) releases.
    held = [run(machine, DS, RIGHT_UP) for _ in range(13)]
    assert held == [LS] * 13 and machine.holding_reference
    assert run(machine, DS, RIGHT_UP) is DS
    assert machine.released_by_timeout and not machine.holding_reference
    assert run(machine, DS, RIGHT_UP) is DS and not machine.released_by_timeout


def test_operator_switching_stance_during_a_hold_is_served_after_the_landing():
    machine = StanceStateMachine(CONFIG, DT_S)
    run(machine, LS, BOTH_DOWN)
    run(machine, LS, RIGHT_UP)
    assert run(machine, RS, RIGHT_UP) is LS and machine.holding_reference
    assert run(machine, RS, BOTH_DOWN) is DS  # right foot landed
    assert run(machine, RS, BOTH_DOWN) is RS  # then the pending operator stance


def test_operator_lifting_the_same_foot_again_ends_the_hold():
    machine = StanceStateMachine(CONFIG, DT_S)
    run(machine, LS, BOTH_DOWN)
    run(machine, LS, RIGHT_UP)
    run(machine, DS, RIGHT_UP)
    assert machine.holding_reference
    assert run(machine, LS, RIGHT_UP) is LS and not machine.holding_reference
    assert run(machine, LS, BOTH_DOWN) is DS  # and an early landing still counts


@pytest.mark.parametrize(
    "kwargs",
    [
        {"height_threshold_m": 0.0},
        {"height_threshold_m": 0.05, "hysteresis_m": 0.05},
        {"hysteresis_m": -0.01},
        {"max_reference_hold_s": 0.0},
    ],
)
def test_config_rejects_bad_values(kwargs):
    with pytest.raises(ValueError):
        StanceConfig(**kwargs)


def test_machine_rejects_bad_period():
    with pytest.raises(ValueError, match="control_period_s"):
        StanceStateMachine(CONFIG, 0.0)


def test_hysteresis_stops_chatter_when_the_difference_hovers_at_the_threshold():
    rng = np.random.default_rng(0)
    # The left foot rises to 6 cm, then hovers at 5 cm +- 4 mm (inside the 1 cm band); the
    # character's left foot stays in the air throughout.
    left_heights_m = np.concatenate(
        [np.linspace(0, 0.06, 10), 0.05 + rng.uniform(-4e-3, 4e-3, 200)]
    )

    def flickers(config: StanceConfig) -> tuple[int, int, StanceState]:
        machine = StanceStateMachine(config, DT_S)
        operator_states, holds = [], []
        for height_m in left_heights_m:
            state = machine.update(height_m, 0.0, height_m < 0.01, True)
            operator_states.append(machine.operator_state)
            holds.append(machine.holding_reference)
        changes = sum(
            a is not b for a, b in zip(operator_states, operator_states[1:], strict=False)
        )
        hold_starts = sum(b and not a for a, b in zip(holds, holds[1:], strict=False))
        return changes, hold_starts, state

    # The paper's plain threshold flickers RS <-> DS and starts a reference hold each time.
    changes, hold_starts, state = flickers(StanceConfig(height_threshold_m=0.05, hysteresis_m=0.0))
    assert changes > 10 and hold_starts > 5 and state is RS
    assert flickers(CONFIG) == (1, 0, RS)


FAR, OVER_RIGHT, OVER_LEFT = (0.09, 0.09), (0.17, 0.02), (0.02, 0.17)  # COM to (left, right) ankles
SHIFT = StanceConfig(
    height_threshold_m=0.05,
    hysteresis_m=0.01,
    max_reference_hold_s=0.1,
    weight_shift_tolerance_m=0.03,
    max_weight_shift_s=10 * DT_S,
)


def shift_run(machine, operator, contacts, com_to_ankles):
    return machine.update(*OPERATOR[operator], *contacts, lambda: com_to_ankles)


def test_lift_off_waits_until_the_com_is_over_the_stance_ankle():
    machine = StanceStateMachine(SHIFT, DT_S)
    for _ in range(3):
        assert shift_run(machine, RS, BOTH_DOWN, FAR) is DS
        assert machine.shifting_to is RS
    assert machine.weight_shift_s == pytest.approx(3 * DT_S)
    assert shift_run(machine, RS, BOTH_DOWN, OVER_LEFT) is DS  # over the wrong ankle
    assert shift_run(machine, RS, BOTH_DOWN, OVER_RIGHT) is RS
    assert machine.shifting_to is None and not machine.weight_shift_timed_out


def test_a_weight_shift_gives_up_after_its_maximum():
    machine = StanceStateMachine(SHIFT, DT_S)
    states = [shift_run(machine, LS, BOTH_DOWN, FAR) for _ in range(11)]
    assert states[:10] == [DS] * 10  # 10 ticks = max_weight_shift_s
    assert states[10] is LS and machine.weight_shift_timed_out


def test_a_shift_ends_when_the_operator_returns_to_double_stance():
    machine = StanceStateMachine(SHIFT, DT_S)
    shift_run(machine, RS, BOTH_DOWN, FAR)
    assert shift_run(machine, DS, BOTH_DOWN, FAR) is DS
    assert machine.shifting_to is None and machine.weight_shift_s == 0
    assert shift_run(machine, LS, BOTH_DOWN, FAR) is DS and machine.shifting_to is LS
    assert machine.weight_shift_s == pytest.approx(DT_S)  # a new shift counts from zero


def test_no_weight_shift_lifts_at_once_as_the_paper():
    paper = StanceConfig(height_threshold_m=0.05, hysteresis_m=0.01, max_weight_shift_s=0.0)
    machine = StanceStateMachine(paper, DT_S)
    assert shift_run(machine, RS, BOTH_DOWN, FAR) is RS
    assert machine.shifting_to is None


@pytest.mark.parametrize(
    "field, value",
    [
        ("weight_shift_tolerance_m", 0.0),
        ("weight_shift_tolerance_m", np.nan),
        ("max_weight_shift_s", -0.1),
    ],
)
def test_weight_shift_settings_are_validated(field, value):
    with pytest.raises(ValueError, match=field):
        StanceConfig(**{field: value})
