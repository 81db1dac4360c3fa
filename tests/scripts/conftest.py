"""Fixtures of the scripts' tests: the scripts are files, not modules of the package."""

from __future__ import annotations

import importlib.util
import sys
import types
from collections.abc import Callable
from pathlib import Path

import pytest

SCRIPTS_DIR = Path(__file__).resolve().parents[2] / "scripts"


def _load_script(name: str) -> types.ModuleType:
    """scripts/NAME.py, imported as a module named NAME (registered in sys.modules: a
    dataclass looks its module up there)."""
    spec = importlib.util.spec_from_file_location(name, SCRIPTS_DIR / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module
    spec.loader.exec_module(module)
    return module


@pytest.fixture(scope="session")
def load_script() -> Callable[[str], types.ModuleType]:
    """`_load_script`: ``load_script("reference_walk")``."""
    return _load_script
