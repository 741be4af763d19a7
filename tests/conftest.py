"""Shared fixtures: the repository root and the validated paper config."""

from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="session")
def root() -> Path:
    return ROOT


@pytest.fixture(scope="session")
def paper_config() -> dict:
    from sandrepro import config

    return config.load(ROOT / "config" / "config.yaml")
