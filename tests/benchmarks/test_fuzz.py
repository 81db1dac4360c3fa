"""The fuzz bench: a reduced pass finds no crash, and it does count crashes when there are."""

from __future__ import annotations

import json

import numpy as np
import pytest

from styleteleop.benchmarks.fuzz import (
    BVH_MUTATORS,
    BYTE_MUTATORS,
    JSON_MUTATORS,
    bvh_seed_files,
    format_fuzz_table,
    kinect_seed_files,
    mutate,
    recording_invariant_violations,
    run_fuzz,
)
from styleteleop.capture.source import load_recording
from styleteleop.errors import InputError


def test_reduced_pass_finds_no_crash():
    result = run_fuzz(cases=150, seed=7)["fuzz"]
    assert result["cases"] == 150
    assert result["crashes"] == 0, result["examples"]
    # Not vacuous: both readers both accepted and refused files.
    assert result["outcomes"]["accepted"] > 0 and result["outcomes"]["input_error"] > 0
    assert "fuzz: 150 cases" in format_fuzz_table({"fuzz": result})


def test_built_in_seed_files_are_valid_and_read_through_the_cli_entry_point(tmp_path):
    seeds = kinect_seed_files() + bvh_seed_files()
    assert {seed.suffix for seed in seeds} == {".json", ".bvh"}
    for index, seed in enumerate(seeds):
        path = tmp_path / f"seed{index}{seed.suffix}"
        path.write_bytes(seed.data)
        assert recording_invariant_violations(load_recording(str(path))) == [], seed.name


def test_the_same_seed_gives_the_same_cases():
    seed_file = bvh_seed_files()[0]
    first = [mutate(seed_file, np.random.default_rng(3)) for _ in range(20)]
    again = [mutate(seed_file, np.random.default_rng(3)) for _ in range(20)]
    assert first == again
    assert any(case.data != seed_file.data for case in first)


def test_every_mutator_runs_and_changes_its_seed():
    rng = np.random.default_rng(0)
    kinect, bvh = kinect_seed_files()[0], bvh_seed_files()[0]
    for name, mutator in BYTE_MUTATORS.items():
        assert any(mutator(bvh.data, rng)[0] != bvh.data for _ in range(5)), name
    for name, mutator in JSON_MUTATORS.items():
        changed = 0
        for _ in range(10):
            document = json.loads(kinect.data)
            mutator(document, rng)
            changed += document != json.loads(kinect.data)
        assert changed > 0, name
    for name, mutator in BVH_MUTATORS.items():
        lines = bvh.data.decode().splitlines()
        changed = 0
        for _ in range(10):
            mutated = list(lines)
            mutator(mutated, rng)
            changed += mutated != lines
        assert changed > 0, name


def test_a_reader_that_raises_key_error_is_counted_as_a_crash():
    def broken_reader(spec: str):
        raise KeyError("joint_positions")

    result = run_fuzz(cases=12, seed=0, reader=broken_reader)["fuzz"]
    assert result["crashes"] == 12 and result["by_kind"] == {"KeyError": 12}
    assert result["examples"][0]["exception"] == "KeyError"


def test_bad_messages_broken_recordings_and_hangs_are_crashes_too():
    def vague_reader(spec: str):
        raise InputError("somewhere else", "", "bad")

    def lying_reader(spec: str):
        recording = load_recording("clip:walk")
        object.__setattr__(recording, "frames", recording.frames[::-1])  # time runs backwards
        return recording

    def hanging_reader(spec: str):
        while True:
            pass

    assert run_fuzz(cases=2, reader=vague_reader)["fuzz"]["by_kind"] == {"bad_message": 2}
    assert run_fuzz(cases=2, reader=lying_reader)["fuzz"]["by_kind"] == {"invariant": 2}
    hung = run_fuzz(cases=1, reader=hanging_reader, case_timeout_s=0.2)["fuzz"]
    assert hung["by_kind"] == {"timeout": 1}


@pytest.mark.parametrize("cases", [0, -1])
def test_case_count_is_validated(cases):
    with pytest.raises(ValueError, match="cases"):
        run_fuzz(cases=cases)


def test_pass_over_the_shared_recordings_finds_no_crash(dev_data_dir):
    result = run_fuzz(cases=60, seed=11, seeds_dir=dev_data_dir)["fuzz"]
    assert len(result["seeds"]) > len(kinect_seed_files() + bvh_seed_files())
    assert result["crashes"] == 0, result["examples"]
