"""impactlog.spatial against independent oracles: Pinocchio and scipy's Rotation."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from scipy.spatial.transform import Rotation

from impactlog import spatial
from impactlog.errors import ModelError

RNG = np.random.default_rng(7)
# uniform rotations: normalised Gaussian quaternions (Rotation.random's seed keyword is ``rng`` from
# SciPy 1.15 and ``random_state`` before: this works across the whole supported range)
ROT = Rotation.from_quat(RNG.standard_normal((300, 4)))
# the special cases: identity, the three half turns (Shepperd's other branches), a quarter turn
SPECIAL = np.array([[0, 0, 0, 1.0], [1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, np.sqrt(0.5), np.sqrt(0.5)]])
QUATS = np.r_[ROT.as_quat(), SPECIAL]


def test_quat_to_matrix_matches_pinocchio() -> None:
    """Quaternions qx qy qz qw give Pinocchio's rotation for every sample, normalised first."""
    got = spatial.quat_to_matrix(3.0 * QUATS)
    for q, r in zip(QUATS, got, strict=True):
        np.testing.assert_allclose(r, pin.XYZQUATToSE3(np.r_[0.0, 0.0, 0.0, q]).rotation, atol=1e-14)
    assert spatial.quat_to_matrix(QUATS[0]).shape == (3, 3)
    assert spatial.quat_to_matrix(np.tile(QUATS[:3], (2, 1, 1))).shape == (2, 3, 3, 3)


def test_quat_to_matrix_zero_norm() -> None:
    """A zero quaternion is a ModelError, not NaNs."""
    with pytest.raises(ModelError, match="base quaternion of zero norm"):
        spatial.quat_to_matrix(np.zeros((2, 4)))


def test_matrix_to_quat_matches_scipy() -> None:
    """Matrix -> quaternion equals scipy's canonical (qw >= 0) quaternion, half turns included."""
    mats = Rotation.from_quat(QUATS).as_matrix()
    got = spatial.matrix_to_quat(mats)
    want = Rotation.from_matrix(mats).as_quat(canonical=True)
    same = np.minimum(np.abs(got - want).max(axis=1), np.abs(got + want).max(axis=1))  # qw = 0: either sign
    assert same.max() < 1e-14
    assert np.all(got[:, 3] >= 0)
    np.testing.assert_allclose(np.linalg.norm(got, axis=1), 1.0, atol=1e-15)


def test_rpy_convention() -> None:
    """rpy is R = Rz(yaw) Ry(pitch) Rx(roll) (Pinocchio's rpyToMatrix); -90 deg pitch turns x up."""
    rpy = RNG.uniform(-3.0, 3.0, (50, 3))
    got = spatial.rpy_to_matrix(rpy)
    for a, r in zip(rpy, got, strict=True):
        np.testing.assert_allclose(r, pin.rpy.rpyToMatrix(*a), atol=1e-15)
    np.testing.assert_allclose(
        spatial.rpy_to_matrix(np.radians([0.0, -90.0, 0.0])) @ [1.0, 0, 0], [0, 0, 1.0], atol=1e-15
    )


def test_matrix_to_rpy_inverts_and_matches_scipy() -> None:
    """Matrix -> rpy gives scipy's extrinsic xyz angles and reproduces the matrix."""
    mats = ROT.as_matrix()
    got = spatial.matrix_to_rpy(mats)
    np.testing.assert_allclose(got, ROT.as_euler("xyz"), atol=1e-12)
    np.testing.assert_allclose(Rotation.from_euler("xyz", got).as_matrix(), mats, atol=1e-14)


@pytest.mark.parametrize("pitch_deg", [90.0, -90.0])
def test_matrix_to_rpy_gimbal_lock(pitch_deg: float) -> None:
    """At pitch +-90 deg the rotation is reproduced (roll carries roll -+ yaw, yaw = 0)."""
    mats = Rotation.from_euler(
        "xyz", [[0.3, np.radians(pitch_deg), -0.5], [0.0, np.radians(pitch_deg), 0.0]]
    ).as_matrix()
    got = spatial.matrix_to_rpy(mats)
    np.testing.assert_allclose(got[:, 1], np.radians(pitch_deg), atol=1e-15)
    np.testing.assert_allclose(got[:, 2], 0.0, atol=0)
    np.testing.assert_allclose(Rotation.from_euler("xyz", got).as_matrix(), mats, atol=1e-14)


def test_axis_angle_and_products_match_scipy() -> None:
    """Axis-angle turns, quaternion products, conjugates and rotation vectors agree with scipy."""
    axis = np.array([0.3, -0.5, 0.8]) / np.linalg.norm([0.3, -0.5, 0.8])
    ang = RNG.uniform(-4.0, 4.0, 40)
    ref = Rotation.from_rotvec(ang[:, None] * axis)
    np.testing.assert_allclose(spatial.axis_angle_to_matrix(axis, ang), ref.as_matrix(), atol=1e-14)
    q = spatial.axis_angle_to_quat(axis, ang)
    np.testing.assert_allclose(Rotation.from_quat(q).as_matrix(), ref.as_matrix(), atol=1e-14)
    a, b = ROT[:40], ROT[40:80]
    prod = spatial.quat_multiply(a.as_quat(), b.as_quat())
    np.testing.assert_allclose(Rotation.from_quat(prod).as_matrix(), (a * b).as_matrix(), atol=1e-14)
    inv = spatial.quat_conjugate(a.as_quat())
    np.testing.assert_allclose(Rotation.from_quat(inv).as_matrix(), a.inv().as_matrix(), atol=1e-14)
    np.testing.assert_allclose(
        spatial.matrix_to_rotvec(ref.as_matrix()), spatial.quat_to_rotvec(ref.as_quat()), atol=1e-13
    )
    np.testing.assert_allclose(
        np.linalg.norm(spatial.quat_to_rotvec(q), axis=1), np.abs(np.mod(ang + np.pi, 2 * np.pi) - np.pi), atol=1e-12
    )


def test_row_and_column_products_match_numpy() -> None:
    """The sample-first and sample-last products equal numpy's matmul and cross on the same data."""
    m = ROT[:20].as_matrix()
    v, w = RNG.normal(size=(20, 3)), RNG.normal(size=(20, 3))
    mc, vc, wc = spatial.samples_last(m), spatial.samples_last(v), spatial.samples_last(w)
    np.testing.assert_allclose(spatial.cross_rows(v, w), np.cross(v, w), atol=1e-15)
    np.testing.assert_allclose(spatial.matvec_rows(m, v), (m @ v[:, :, None])[:, :, 0], atol=1e-15)
    np.testing.assert_allclose(spatial.cross_columns(vc, wc).T, np.cross(v, w), atol=1e-15)
    np.testing.assert_allclose(spatial.matvec_columns(mc, vc).T, (m @ v[:, :, None])[:, :, 0], atol=1e-15)
    np.testing.assert_allclose(
        spatial.transposed_matvec_columns(mc, vc).T, (np.swapaxes(m, 1, 2) @ v[:, :, None])[:, :, 0], atol=1e-15
    )
    np.testing.assert_allclose(np.moveaxis(spatial.matmul_columns(mc, mc), -1, 0), m @ m, atol=1e-15)
    np.testing.assert_allclose(np.moveaxis(spatial.matmul_columns(mc, m[0]), -1, 0), m @ m[0], atol=1e-15)


def test_as_samples_shapes_and_message() -> None:
    """One sample or n samples are accepted; any other shape names the argument, expected and found."""
    arr, single = spatial.as_samples(np.zeros(3), 3, "q")
    assert arr.shape == (1, 3) and single
    arr, single = spatial.as_samples(np.zeros((5, 3)), 3, "q")
    assert arr.shape == (5, 3) and not single
    with pytest.raises(ModelError, match=r"^q: expected shape \(n, 3\) or \(3,\), found \(5, 4\)$"):
        spatial.as_samples(np.zeros((5, 4)), 3, "q")


def test_quat_turn_rotvec_about_one_axis() -> None:
    """The turn between two poses about one axis is the angle difference times the axis (world axes)."""
    axis = np.array([0.0, 0.6, 0.8])
    a0, a1 = RNG.uniform(-1.0, 1.0, 30), RNG.uniform(-1.0, 1.0, 30)
    got = spatial.quat_turn_rotvec(spatial.axis_angle_to_quat(axis, a0), spatial.axis_angle_to_quat(axis, a1))
    np.testing.assert_allclose(got, (a1 - a0)[:, None] * axis, atol=1e-14)
