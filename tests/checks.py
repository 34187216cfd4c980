"""Checks shared by the tests: a damaged input refused strictly and read leniently, an error's message."""

from __future__ import annotations

import warnings
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from impactlog import parsers
from impactlog.errors import ParseError
from impactlog.store import Signal, Trial


def refused_then_lenient(
    read: Callable[..., Trial], path: str | Path, match: str, *, warns: str | None = None, **kw: Any
) -> Trial:
    """``read(path, **kw)`` raises a ParseError whose message matches ``match`` (a regex: ``re.escape``
    an exact message); ``read(path, lenient=True, **kw)`` warns a ParserWarning (matching ``warns`` if
    given) and its trial is returned for the test's assertions."""
    with pytest.raises(ParseError, match=match):
        read(path, **kw)
    with pytest.warns(parsers.ParserWarning, match=warns):
        return read(path, lenient=True, **kw)


def message_of(kind: type[Exception], call: Callable[..., object], *args: Any, **kw: Any) -> str:
    """The message of the ``kind`` error that ``call(*args, **kw)`` raises (the test fails if it raises none),
    for an exact comparison."""
    with pytest.raises(kind) as e:
        call(*args, **kw)
    return str(e.value)


def assert_bit_exact(got: Signal, want: Signal, *same: str) -> None:
    """``got`` has ``want``'s times and its values bit for bit (the float64 bit patterns), and the same
    attributes ``same`` (``"columns"``, ``"frame"``...): what a write -> read identity asserts per signal."""
    assert np.array_equal(got.t_ns, want.t_ns), want.name
    assert got.values.view(np.uint64).tolist() == want.values.view(np.uint64).tolist(), want.name
    for attr in same:
        assert getattr(got, attr) == getattr(want, attr), (want.name, attr)


def write_then_read(
    write: Callable[[Trial, Path], object], read: Callable[..., Trial], trial: Trial, path: Path, **read_kw: Any
) -> Trial:
    """``trial`` written to ``path`` by ``write`` and read back by ``read(path, **read_kw)``, any warning an
    error (a file the writer made reads without one)."""
    write(trial, path)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        return read(path, **read_kw)


def every_joint_kind_chain(*, free_flyer: bool = False) -> tuple[Any, Any]:
    """A 6-joint serial chain with every joint kind the compiled loops branch on (aligned axes of both
    signs, an oblique axis, a fixed rotation, a prismatic joint) ending in frame ``tip``, as a Pinocchio
    model (on a free-flyer base with ``free_flyer``) and as ``kinematics.ChainArrays`` (the loops' arrays;
    its joint columns are the chain's own, 0-5)."""
    # Pinocchio here: only the tests of the compiled loops build this chain
    import pinocchio as pin

    from impactlog import kinematics

    model = pin.Model()
    parent = model.addJoint(0, pin.JointModelFreeFlyer(), pin.SE3.Identity(), "base") if free_flyer else 0
    rot_y = pin.utils.rotate("y", 0.3) @ pin.utils.rotate("z", -0.7)
    joints = [  # (joint model, fixed rotation, fixed translation, axis, aligned index, sign, revolute)
        (pin.JointModelRX(), np.eye(3), [0.0, 0.1, -0.05], [1, 0, 0], 0, 1.0, True),
        (pin.JointModelRevoluteUnaligned(0.0, -1.0, 0.0), np.eye(3), [0.02, 0.0, -0.3], [0, -1, 0], 1, -1.0, True),
        (pin.JointModelRZ(), rot_y, [0.0, 0.01, -0.3], [0, 0, 1], -1, 1.0, True),  # rot0 not the identity
        (pin.JointModelRevoluteUnaligned(0.6, 0.0, 0.8), np.eye(3), [0.1, 0.0, 0.0], [0.6, 0, 0.8], -1, 1.0, True),
        (pin.JointModelPZ(), np.eye(3), [0.0, 0.0, -0.1], [0, 0, 1], -1, 1.0, False),
        (pin.JointModelRZ(), np.eye(3), [0.0, -0.02, -0.05], [0, 0, 1], 2, 1.0, True),
    ]
    for k, (jm, r, t, *_rest) in enumerate(joints):
        parent = model.addJoint(parent, jm, pin.SE3(r, np.array(t)), f"j{k}")
    place = pin.SE3(pin.utils.rotate("x", 0.2), np.array([0.03, 0.0, -0.04]))
    model.addFrame(pin.Frame("tip", parent, 0, place, pin.FrameType.OP_FRAME))
    chain = kinematics.ChainArrays(
        np.arange(len(joints), dtype=np.int64),
        np.array([j[1] for j in joints], dtype=np.float64),
        np.array([j[3] for j in joints], dtype=np.float64),
        np.array([j[6] for j in joints], dtype=np.bool_),
        np.array([j[2] for j in joints], dtype=np.float64),
        np.array(
            [(float(j[4]), j[5], 1.0 if j[4] >= 0 and np.allclose(j[1], np.eye(3)) else 0.0) for j in joints],
            dtype=np.float64,
        ),
        np.ascontiguousarray(place.rotation),
        np.ascontiguousarray(place.translation),
    )
    return model, chain
