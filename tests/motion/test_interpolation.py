"""motion.interpolation.slerp repeats scipy's two-key Slerp: checked against it on random
pairs (unnormalised, near-equal, equal and antipodal), and on a hand-computed case.

With scipy 1.17 the results are bit-identical (how the motion stage's speed-up was shown to
change nothing); the tolerance 1e-14 keeps another scipy's rounding from failing the maths."""

import math

import numpy as np
import pytest
from scipy.spatial.transform import Rotation, Slerp

from styleteleop.motion.interpolation import slerp


def test_slerp_matches_scipy_slerp():
    rng = np.random.default_rng(11)
    for case in range(3000):
        start = rng.normal(size=4) * rng.uniform(0.5, 2.0)
        kind = case % 4
        if kind == 0:
            end = rng.normal(size=4)
        elif kind == 1:  # under scipy's small-angle threshold
            end = start + rng.normal(size=4) * 10.0 ** rng.uniform(-9, -4)
        elif kind == 2:
            end = start.copy()
        else:  # the same rotation, other sign: the shorter arc is no turn at all
            end = -start
        weight = (0.0, 1.0, rng.uniform())[case % 3]
        expected = Slerp([0.0, 1.0], Rotation.from_quat([start, end]))(weight).as_quat()
        np.testing.assert_allclose(slerp(start, end, weight), expected, rtol=0, atol=1e-14)


def test_slerp_halfway_to_a_quarter_turn_is_an_eighth_turn():
    quarter_turn_about_z = np.array([0.0, 0.0, math.sin(math.pi / 4), math.cos(math.pi / 4)])
    halfway = slerp(np.array([0.0, 0.0, 0.0, 1.0]), quarter_turn_about_z, 0.5)
    np.testing.assert_allclose(
        halfway, [0.0, 0.0, math.sin(math.pi / 8), math.cos(math.pi / 8)], atol=1e-15
    )


@pytest.mark.parametrize("weight", [-0.1, 1.5, math.nan])
def test_slerp_rejects_weights_outside_the_unit_interval(weight):
    identity = np.array([0.0, 0.0, 0.0, 1.0])
    with pytest.raises(ValueError, match="weight"):
        slerp(identity, identity, weight)
