"""Writes a studio makes to its own GUI controls, told apart from the user's changes."""

from __future__ import annotations

import contextlib
import threading
from collections.abc import Iterator
from typing import Any


class QuietWrites:
    """Writes the studio makes to its own controls, marked per thread.

    viser runs a control's callbacks when its value is assigned; a callback that sees
    ``active`` knows the write came from the studio (a revert, a sync from the simulator or
    the ROS graph), not from the user, and ignores it.
    """

    def __init__(self) -> None:
        self._local = threading.local()

    @contextlib.contextmanager
    def writing(self) -> Iterator[None]:
        prev = getattr(self._local, "active", False)
        self._local.active = True
        try:
            yield
        finally:
            self._local.active = prev

    @property
    def active(self) -> bool:
        return bool(getattr(self._local, "active", False))

    def set(self, handle: Any, value: Any) -> None:
        """Set ``handle.value`` (only if it differs) as a studio write."""
        with self.writing():
            if handle.value != value:
                handle.value = value
