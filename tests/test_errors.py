"""InputError: its one-line message, and it survives pickling (a worker process's error)."""

import pickle

from styleteleop.errors import InputError


def test_input_error_names_source_place_and_problem():
    assert str(InputError("walk.bvh", "line 40", "bad channel")) == "walk.bvh: line 40: bad channel"
    assert str(InputError("clip:nope", "", "unknown clip")) == "clip:nope: unknown clip"


def test_input_error_round_trips_through_pickle():
    error = pickle.loads(pickle.dumps(InputError("walk.bvh", "frame 3", "NaN position")))
    assert (error.source, error.place, error.problem) == ("walk.bvh", "frame 3", "NaN position")
    assert str(error) == "walk.bvh: frame 3: NaN position"
