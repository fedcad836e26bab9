"""Shared fixtures: the repository root and the hsg binary the Makefile built (``HSG``)."""

import os
import pathlib

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[2]


@pytest.fixture(scope="session")
def root() -> pathlib.Path:
    return ROOT


@pytest.fixture(scope="session")
def hsg_binary() -> str:
    path = os.environ.get("HSG")
    if not path or not os.path.exists(path):
        pytest.fail("set HSG to the hsg binary (make test-python does)")
    return path
