"""planner.types.frozen_of: the control loop's shortcut for frozen dataclasses equals the
generated ``__init__``, and stays valid for the classes it is used on."""

from __future__ import annotations

import dataclasses
import inspect

import numpy as np
import pytest

from planner.control.apf import Forces
from planner.control.collision import PathFollow, Prediction
from planner.control.controller import Command
from planner.control.regulation import SpeedLimit
from planner.types import Pose2D, Twist2D, frozen_of

_Z = np.zeros(2)
CASES = {
    SpeedLimit: {
        "limit": 0.2,
        "curvature_scale": 0.5,
        "proximity_scale": 1.0,
        "approach_scale": 0.7,
        "nearest": 0.3,
    },
    Prediction: {
        "twist": Twist2D(0.1, 0.2),
        "scale": 0.5,
        "behaviour": "approach",
        "time_to_collision": 0.8,
        "trail": np.zeros((3, 3)),
    },
    PathFollow: {
        "path": np.zeros((2, 2)),
        "s": np.zeros(2),
        "progress": 0.1,
        "lookahead": 0.6,
        "kp": 2.5,
        "rotate_angle": 0.8,
        "w_max": 2.84,
    },
    Command: {
        "twist": Twist2D(0.1, -0.3),
        "forces": Forces(_Z, _Z, _Z),
        "lookahead_point": _Z,
        "mode": "apf",
        "heading_error": 0.25,
        "field": None,
        "speed_limit": SpeedLimit(0.2),
        "prediction": None,
        "movers": np.zeros((0, 5)),
    },
}


@pytest.mark.parametrize("cls", list(CASES), ids=lambda c: c.__name__)
def test_frozen_of_equals_the_constructor(cls: type) -> None:
    fields = CASES[cls]
    assert set(fields) == {f.name for f in dataclasses.fields(cls)}
    fast = frozen_of(cls, **fields)
    slow = cls(**fields)
    assert type(fast) is cls
    for name in fields:
        assert getattr(fast, name) is getattr(slow, name)
    if cls.__dataclass_params__.eq and not any(isinstance(v, np.ndarray) for v in fields.values()):
        assert fast == slow
    with pytest.raises(dataclasses.FrozenInstanceError):
        setattr(fast, next(iter(fields)), 0.0)


@pytest.mark.parametrize("cls", list(CASES), ids=lambda c: c.__name__)
def test_the_classes_made_this_way_have_nothing_init_would_do(cls: type) -> None:
    """No ``__post_init__``, no slots, no init-only or non-init fields: the shortcut
    skips nothing ``__init__`` would do."""
    assert not hasattr(cls, "__post_init__")
    assert "__slots__" not in vars(cls)
    assert all(f.init for f in dataclasses.fields(cls))


#: the frozen dataclasses the control loop makes every step, with an ``__init__`` written
#: out (``init=False``) that stores the fields without ``object.__setattr__``
HAND_WRITTEN = [Pose2D, Twist2D, Forces, SpeedLimit, Prediction, Command]


@pytest.mark.parametrize("cls", HAND_WRITTEN, ids=lambda c: c.__name__)
def test_a_written_out_init_is_the_one_dataclass_would_generate(cls: type) -> None:
    """Its parameters are the fields in order with their defaults, it sets every field and
    nothing else (by position and by keyword), and the instance stays frozen."""
    assert cls.__dataclass_params__.init is False and cls.__dataclass_params__.frozen
    fields = dataclasses.fields(cls)
    params = list(inspect.signature(cls.__init__).parameters.values())[1:]
    assert [p.name for p in params] == [f.name for f in fields]
    for p, f in zip(params, fields, strict=True):
        want = inspect.Parameter.empty if f.default is dataclasses.MISSING else f.default
        assert p.default == want, f.name
    values = [object() for _ in fields]  # distinct markers: each field gets its own
    for obj in (cls(*values), cls(**{f.name: v for f, v in zip(fields, values, strict=True)})):
        assert vars(obj) == {f.name: v for f, v in zip(fields, values, strict=True)}
        with pytest.raises(dataclasses.FrozenInstanceError):
            setattr(obj, fields[0].name, 0.0)
    required = [f for f in fields if f.default is dataclasses.MISSING]
    short = cls(*values[: len(required)])  # the defaults fill the rest
    for f in fields[len(required) :]:
        assert getattr(short, f.name) == f.default
