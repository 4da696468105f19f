"""Integration tests: whole commands, processes, sockets and real ROS stacks (marked ``integration``;
``pytest -m "not integration"`` runs the tests of the library's modules alone)."""

from pathlib import Path

import pytest

HERE = Path(__file__).resolve().parent


def pytest_collection_modifyitems(config, items):
    for item in items:
        if HERE in Path(str(item.fspath)).resolve().parents:
            item.add_marker(pytest.mark.integration)
