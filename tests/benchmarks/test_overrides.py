"""`--set SECTION.FIELD=VALUE`: parsed against the configs' field types, bad ones named."""

from __future__ import annotations

import dataclasses
import math

import pytest

from styleteleop.benchmarks.overrides import NO_OVERRIDES, PRESETS, parse_overrides
from styleteleop.control.controller import ControllerConfig
from styleteleop.control.pid import PidGains
from styleteleop.errors import InputError
from styleteleop.presets import (
    DEFAULT_PRESET,
    METHODS,
    PAPER,
    WHOLE_BODY_WALKER,
    whole_body_walker,
    with_method,
)
from styleteleop.teleop import TeleopConfig


def test_each_section_and_type_reaches_its_field() -> None:
    overrides = parse_overrides(
        [
            "controller.com_kp_n_per_m=500",
            "controller.use_crvc=false",
            "controller.crvc_force_through=welded_feet",
            "controller.max_damping_per_step=inf",
            "controller.max_damping_per_step_overrides.ankle=0.3",
            "motion.max_leg_extension=none",
            "motion.hold_planted_toes=no",
            "motion.stance.max_weight_shift_s=1.25",
            "motion.balance.stance_hip_weight_w0=0.3",
            "motion.walker_legs.step_width_m=0.2",
            "world.ground_damping_n_s_per_m=300",
            "processing.body_window_s=0.5",
            "processing.joint_filter.min_cutoff_hz=0.5",
            "processing.side_swap.enabled=false",
        ]
    )
    config = overrides.teleop(TeleopConfig())
    default = TeleopConfig()
    assert config.controller == dataclasses.replace(
        default.controller,
        com_kp_n_per_m=500.0,
        use_crvc=False,
        crvc_force_through="welded_feet",
        max_damping_per_step=math.inf,
        # merged into the default caps, not replacing them
        max_damping_per_step_overrides={"hip.twist": 0.2, "ankle": 0.3},
    )
    assert config.motion.max_leg_extension is None
    assert config.motion.hold_planted_toes is False
    assert config.motion.stance.max_weight_shift_s == 1.25
    assert config.motion.balance.stance_hip_weight_w0 == 0.3
    assert config.motion.walker_legs.step_width_m == 0.2
    assert config.world == dataclasses.replace(default.world, ground_damping_n_s_per_m=300.0)
    assert config.processing.body_window_s == 0.5
    assert config.processing.joint_filter.min_cutoff_hz == 0.5
    assert config.processing.position_filter == default.processing.position_filter
    assert config.processing.side_swap.enabled is False
    # everything not named keeps its default
    assert config.motion.stance.height_threshold_m == default.motion.stance.height_threshold_m
    assert config.motion.engage_s == default.motion.engage_s
    assert overrides.options[0] == "controller.com_kp_n_per_m=500"


def test_pid_gains_per_joint_kind_keep_the_base_ki_with_kp_kd() -> None:
    overrides = parse_overrides(["controller.pid.ankle=300:10", "controller.pid.knee=400:1:30"])
    table3 = ControllerConfig.paper_table3()
    for base in (ControllerConfig(), table3):
        gains = overrides.controller(base).pid_gains
        assert gains["ankle"] == PidGains(300.0, base.pid_gains["ankle"].ki_nm_per_rad_s, 10.0)
        assert gains["knee"] == PidGains(400.0, 1.0, 30.0)
        assert gains["hip"] == base.pid_gains["hip"]
    # a later option on the same field wins
    later = parse_overrides(["controller.pid.ankle=300:10", "controller.pid.ankle=200:5"])
    assert later.controller(ControllerConfig()).pid_gains["ankle"].kp_nm_per_rad == 200.0


def test_a_dotted_map_key_is_one_key() -> None:
    overrides = parse_overrides(["controller.max_damping_per_step_overrides.hip.twist=0.35"])
    caps = overrides.controller(ControllerConfig()).max_damping_per_step_overrides
    assert caps == {"hip.twist": 0.35}


def test_no_overrides_is_the_identity() -> None:
    assert parse_overrides([]).teleop(TeleopConfig()) == TeleopConfig()
    assert NO_OVERRIDES.controller(ControllerConfig()) == ControllerConfig()


@pytest.mark.parametrize(
    ("option", "message"),
    [
        ("controller.com_kp=5", "unknown field 'com_kp' of ControllerConfig; valid: "),
        ("motion.stance.lag=1", "unknown field 'lag' of StanceConfig; valid: height_threshold_m"),
        ("motion.nope=1", "motion.stance.FIELD, motion.balance.FIELD"),
        (
            "ctrl.use_pid=true",
            "unknown section 'ctrl'; valid: controller, controller.whole_body, motion, motion.stance",
        ),
        ("controller", "expected SECTION.FIELD=VALUE"),
        ("motion.stance=3", "expected SECTION.FIELD=VALUE"),
        ("controller.com_kp_n_per_m=stiff", "expected a number, got 'stiff'"),
        ("motion.engage_s=nan", "expected a number, got nan"),
        ("controller.use_crvc=maybe", "expected true or false, got 'maybe'"),
        ("controller.com_kp_n_per_m=-5", "com_kp_n_per_m must be >= 0, got -5.0"),
        ("controller.crvc_force_through=glue", "must be one of ('welded_feet'"),
        ("motion.late_contact=jump", "late_contact must be one of"),
        ("controller.pid.toe=300:10", "KIND one of ankle, chest, elbow, hip, knee, neck"),
        ("controller.pid.ankle=300", "expected KP:KD or KP:KI:KD, got '300'"),
        ("controller.pid.ankle=-1:2", "PidGains.kp_nm_per_rad must be >= 0"),
        ("controller.max_damping_per_step_overrides=0.2", "max_damping_per_step_overrides.KEY"),
        ("controller.max_damping_per_step_overrides.toe=0.2", "unknown key 'toe'"),
        ("controller.use_pid.x=1", "controller.use_pid has no sub-fields"),
        ("world.gui=true", "world.gui is not settable here"),
        ("world.gravity_m_per_s2=3", "world.gravity_m_per_s2 is not settable here"),
        ("processing.control_rate_hz=100", "processing.control_rate_hz is not settable here"),
        ("world.friction=-1", "friction must be >= 0"),
        ("processing.joint_filter=1", "expected SECTION.FIELD=VALUE"),
        ("processing.floor_filter.x=1", "processing.floor_filter is not settable here"),
        ("processing.position_filter.beta=-1", "beta must be >= 0"),
    ],
)
def test_bad_options_name_the_option_and_the_problem(option: str, message: str) -> None:
    with pytest.raises(InputError) as error:
        parse_overrides(["controller.use_gravity=true", option])
    assert error.value.source == "--set"
    assert error.value.place == option  # the culprit, not the good option before it
    assert message in error.value.problem
    assert "\n" not in str(error.value)


def test_the_valid_field_list_names_every_settable_field() -> None:
    with pytest.raises(InputError) as error:
        parse_overrides(["controller.x=1"])
    problem = error.value.problem
    for field in dataclasses.fields(ControllerConfig):
        if field.name == "gravity_m_per_s2":  # the world's, not settable per config
            assert "gravity_m_per_s2" not in problem
            continue
        expected = {
            "pid_gains": "pid.KIND",
            "max_damping_per_step_overrides": "max_damping_per_step_overrides.KEY",
        }.get(field.name, field.name)
        assert expected in problem


def test_sections_can_be_restricted() -> None:
    controller_only = parse_overrides(["controller.use_crvc=false"], sections=("controller",))
    assert controller_only.controller(ControllerConfig()).use_crvc is False
    with pytest.raises(InputError, match="only controller overrides apply"):
        parse_overrides(["motion.engage_s=0"], sections=("controller",))


def test_fields_that_depend_on_each_other_are_checked_together() -> None:
    """sole_forces_full_share must not be below sole_forces_min_share: raising both passes
    in either order, and the one that breaks the pair is the one named."""
    for options in (
        ["controller.sole_forces_min_share=0.4", "controller.sole_forces_full_share=0.45"],
        ["controller.sole_forces_full_share=0.45", "controller.sole_forces_min_share=0.4"],
    ):
        config = parse_overrides(options).controller(ControllerConfig())
        assert (config.sole_forces_min_share, config.sole_forces_full_share) == (0.4, 0.45)
    with pytest.raises(InputError) as caught:
        parse_overrides(["controller.com_kp_n_per_m=500", "controller.sole_forces_min_share=0.4"])
    assert caught.value.place == "controller.sole_forces_min_share=0.4"


@pytest.mark.parametrize("name", sorted(PRESETS))
@pytest.mark.parametrize("base_name", sorted(METHODS))
def test_a_presets_options_give_its_method_from_either_method(name: str, base_name: str) -> None:
    """``--preset NAME`` (`presets_as_options`) turns a run of either method into NAME's
    controller and motion configs, field for field; the rest of the run is kept."""
    base = with_method(TeleopConfig(source="clip:kick", duration_s=3.0), METHODS[base_name]())
    config = parse_overrides(PRESETS[name]).teleop(base)
    method = METHODS[name]()
    assert (config.controller, config.motion) == (method.controller, method.motion)
    assert (config.source, config.duration_s, config.world) == ("clip:kick", 3.0, base.world)


def test_the_presets_set_only_the_fields_they_differ_in() -> None:
    paper, walker = (dict(o.split("=", 1) for o in PRESETS[n]) for n in (PAPER, WHOLE_BODY_WALKER))
    assert paper.keys() == walker.keys()
    assert all(paper[key] != walker[key] for key in paper)
    assert walker["controller.law"] == "whole_body" and paper["controller.law"] == "paper"
    assert walker["motion.walker_legs.max_lift_off_capture_offset_m"] == "0.12"


def test_a_runs_default_method_is_the_whole_body_walker() -> None:
    default, walker = TeleopConfig(), whole_body_walker()
    assert (default.controller, default.motion) == (walker.controller, walker.motion)
    assert DEFAULT_PRESET == WHOLE_BODY_WALKER
