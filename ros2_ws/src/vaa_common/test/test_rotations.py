"""vaa_common.rotations (numpy) agrees with transforms3d and with its float twin so3."""

import math

import numpy as np
import pytest
import transforms3d.euler as te
import transforms3d.quaternions as tq

from vaa_common import so3
from vaa_common.frames import FrameError
from vaa_common.rotations import (
    cross,
    quat_to_rotmat,
    rotation_matrix,
    yaw_of_quaternion,
)


def unit_quaternions(n: int, seed: int = 3) -> np.ndarray:
    q = np.random.default_rng(seed).normal(size=(n, 4))
    return q / np.linalg.norm(q, axis=1, keepdims=True)


def test_the_matrix_of_a_quaternion_is_transforms3ds_and_so3s():
    for q in unit_quaternions(20):
        np.testing.assert_allclose(rotation_matrix(q), tq.quat2mat(q), atol=1e-12)
        np.testing.assert_allclose(quat_to_rotmat(3.0 * q), tq.quat2mat(q), atol=1e-12)
        np.testing.assert_allclose(rotation_matrix(q).ravel(), so3.from_quaternion(q),
                                   atol=1e-12)


def test_the_yaw_of_a_quaternion_is_its_zyx_yaw_and_so3s():
    rng = np.random.default_rng(5)
    for _ in range(30):
        yaw, pitch, roll = rng.uniform(-math.pi, math.pi), rng.uniform(-1.4, 1.4), \
            rng.uniform(-math.pi, math.pi)
        q = te.euler2quat(yaw, pitch, roll, 'rzyx')
        assert yaw_of_quaternion(q) == pytest.approx(yaw, abs=1e-9)
        assert so3.yaw_of(so3.from_quaternion(q)) == pytest.approx(yaw, abs=1e-9)


def test_a_quaternion_that_is_not_one_is_refused_where_it_is_checked():
    with pytest.raises(FrameError):
        quat_to_rotmat((math.nan, 0.0, 0.0, 1.0))
    assert np.isnan(rotation_matrix((math.nan,) * 4)).all()              # unchecked: NaN out


def test_the_cross_product_is_numpys():
    a, b = np.array([0.3, -1.2, 2.0]), np.array([-0.7, 0.1, 0.5])
    np.testing.assert_allclose(cross(a, b), np.cross(a, b))
