"""Frames and transforms for :func:`planner.bag.analysis.analyze_bag`: frame names, the yaw of
a quaternion, the laser's pose in the robot's frame from a bag's TF rows, and positions moved
into another frame through the TF in force at each time (all in 2-D).

A TF row is ``(time ns, parent frame, child frame, x, y, yaw)``.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.typing import NDArray


def _frame(name: str) -> str:
    return name.strip().lstrip("/")


def _quat_yaw(q: Any) -> float:
    return math.atan2(2.0 * (q.w * q.z + q.x * q.y), 1.0 - 2.0 * (q.y * q.y + q.z * q.z))


#: One TF link as the bag readers keep it: (stamp ns, parent, child, x, y, yaw).
TfRow = tuple[int, str, str, float, float, float]


def _tf_rows(ns: int, msg: Any) -> list[TfRow]:
    """The links of one tf2_msgs/TFMessage (``/tf`` or ``/tf_static``) received at ``ns``."""
    rows: list[TfRow] = []
    for tf in msg.transforms:
        tr = tf.transform.translation
        rows.append(
            (
                ns,
                _frame(tf.header.frame_id),
                _frame(tf.child_frame_id),
                float(tr.x),
                float(tr.y),
                _quat_yaw(tf.transform.rotation),
            )
        )
    return rows


def _laser_pose(
    rows: list[tuple[int, str, str, float, float, float]], base: str, laser: str
) -> tuple[float, float, float] | None:
    """(x, y, yaw) of the ``laser`` frame in the ``base`` frame from the first transform of
    each link (a chain of up to 8 links up from the laser), or None."""
    if not laser:
        return None
    if laser == base:
        return (0.0, 0.0, 0.0)
    parent_of: dict[str, tuple[str, float, float, float]] = {}
    for _ns, parent, child, x, y, yaw in rows:
        parent_of.setdefault(child, (parent, x, y, yaw))
    x = y = yaw = 0.0
    frame = laser
    for _ in range(8):
        if frame not in parent_of:
            return None
        parent, px, py, pyaw = parent_of[frame]
        # pose in parent = parent_T_frame * pose in frame
        c, s = math.cos(pyaw), math.sin(pyaw)
        x, y, yaw = px + c * x - s * y, py + s * x + c * y, pyaw + yaw
        frame = parent
        if frame == base or (not base and frame in ("base_link", "base_footprint")):
            return (x, y, yaw)
    return None


def _to_frame(
    rows: list[tuple[int, str, str, float, float, float]],
    parent: str,
    child: str,
    t_ns: NDArray[np.int64],
    xy: NDArray[np.float64],
) -> NDArray[np.float64] | None:
    """``xy`` (in ``child``) in ``parent`` through the latest ``parent -> child`` transform
    at each time (the first one before it), or None if there is none."""
    sel = [(r[0], r[3], r[4], r[5]) for r in rows if r[1] == parent and r[2] == child]
    if not sel:
        return None
    tfs = np.asarray(sel, dtype=np.float64)
    tf_ns = np.asarray([r[0] for r in sel], dtype=np.int64)
    i = np.clip(np.searchsorted(tf_ns, t_ns, side="right") - 1, 0, len(sel) - 1)
    c, s = np.cos(tfs[i, 3]), np.sin(tfs[i, 3])
    out = np.empty_like(xy)
    out[:, 0] = tfs[i, 1] + c * xy[:, 0] - s * xy[:, 1]
    out[:, 1] = tfs[i, 2] + s * xy[:, 0] + c * xy[:, 1]
    return out
