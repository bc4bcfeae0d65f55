"""Test tiers (markers registered in pyproject.toml).

``pytest -m "not slow and not ros and not browser"`` is the unit tier (well under a minute on
two cores); the default run (``bash tests/run.sh``) runs every tier.

* ``ros``: needs Debian's ROS 1 and ``.venv-ros`` (a private roscore, the real nodes);
* ``browser``: drives Debian's Chromium through Playwright;
* ``slow``: whole runs, real benchmark maps, sweeps in worker processes, stress tests
  (marked on the tests themselves, and here for whole modules).
"""

from __future__ import annotations

import pytest

#: test modules whose every test needs ROS, a browser, or is slow
MODULE_MARKS: dict[str, tuple[str, ...]] = {
    "tests/ros/test_ros_integration.py": ("ros", "slow"),
    "tests/ros/test_ros_launch_cli.py": ("ros",),
    "tests/ros/test_studio_ros.py": ("ros", "slow"),
    "tests/studio/test_browser.py": ("browser", "slow"),
    "tests/studio/test_stress.py": ("slow",),
}


def pytest_collection_modifyitems(config: pytest.Config, items: list[pytest.Item]) -> None:
    for item in items:
        module = item.nodeid.split("::", 1)[0]
        for name in MODULE_MARKS.get(module, ()):
            item.add_marker(getattr(pytest.mark, name))
