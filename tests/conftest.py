"""Shared fixtures: the repository root, the validated paper config and a folder with the tiny
run config (robustness_helpers)."""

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


@pytest.fixture(scope="module")
def tiny(tmp_path_factory, root) -> Path:
    """A folder of the test module's own with ``tiny.yaml``, the tiny run config
    (:func:`robustness_helpers.write_tiny_config`)."""
    from robustness_helpers import write_tiny_config

    where = tmp_path_factory.mktemp("tiny")
    write_tiny_config(root, where / "tiny.yaml")
    return where
