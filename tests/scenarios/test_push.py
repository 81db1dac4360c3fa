"""push-step / push-wave: the full form's ball is the one standing still does not survive."""

from __future__ import annotations

from styleteleop.benchmarks.overrides import parse_overrides
from styleteleop.capture.reactive_operator import ReactiveOperatorConfig
from styleteleop.scenarios import push
from styleteleop.scenarios.base import RUN_OVERRIDES


def test_the_ball_is_the_smallest_the_standing_still_character_does_not_survive(
    monkeypatch, tmp_path
) -> None:
    """Each probe is a standing-still run under the scenario's overrides with one ball from
    the scenario's side; a stand-in loop that falls above 7.3 N s puts the ball at the top of
    the bisection's last bracket, 7.5 N s (40 N s halved 6 times: 0.625 N s apart)."""
    probes = []

    class StandIn:
        def __init__(self, config, out, source) -> None:
            probes.append((config, source.config.strategy))

        def run(self) -> dict:
            return {"fell": probes[-1][0].balls[0].impulse_n_s > 7.3}

    monkeypatch.setattr(push, "TeleopRun", StandIn)
    token = RUN_OVERRIDES.set(parse_overrides(["controller.whole_body.support_margin_m=0.05"]))
    try:
        ball, bracket = push.ball_that_fells_standing_still(
            push.SCENARIOS["push-step"], ReactiveOperatorConfig(strategy="step"), 3.0, 5.0, tmp_path
        )
    finally:
        RUN_OVERRIDES.reset(token)
    assert bracket == (6.875, 7.5)
    assert ball.impulse_n_s == 7.5 and ball.hit_time_s == 3.0
    assert len(probes) == 1 + 6  # the range's top, then 6 halvings
    assert {strategy for _, strategy in probes} == {"none"}
    assert {config.controller.whole_body.support_margin_m for config, _ in probes} == {0.05}
    assert {config.duration_s for config, _ in probes} == {8.0}
    front = push.BallHit.from_named(3.0, "front", 1.0)
    assert all(config.balls[0].direction == front.direction for config, _ in probes)
