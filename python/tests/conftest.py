"""Shared paths for the bindings' tests; ctest sets the environment (python/CMakeLists.txt)."""
import os

import pytest

SOURCE_DIR = os.environ.get("CARAVAN_SOURCE_DIR", os.path.join(os.path.dirname(__file__), "..", ".."))


def scenario_path(name):
    return os.path.join(SOURCE_DIR, name)


def tool(variable):
    """The executable ctest names in `variable`, or skip when run outside ctest without it."""
    path = os.environ.get(variable)
    if not path:
        pytest.skip("%s is not set (run the tests through ctest)" % variable)
    return path
