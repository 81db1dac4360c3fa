"""Fixtures: the character's model (axes and limits of its knees and elbows)."""

from __future__ import annotations

import pytest

from styleteleop.processing.stage import load_character_model
from styleteleop.sim.character import CharacterModel


@pytest.fixture(scope="session")
def character_model() -> CharacterModel:
    return load_character_model()
