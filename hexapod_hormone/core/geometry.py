"""Rotations in double precision (PyBullet's own Euler conversion is single precision)."""
import math

import numpy as np


def quaternion_to_rpy(q):
    """Roll, pitch, yaw (rad) of the unit quaternion ``q = (x, y, z, w)``: R = Rz(yaw) Ry(pitch) Rx(roll)."""
    x, y, z, w = q
    roll = math.atan2(2 * (w * x + y * z), 1 - 2 * (x * x + y * y))
    pitch = math.asin(max(-1.0, min(1.0, 2 * (w * y - z * x))))
    yaw = math.atan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))
    return np.array([roll, pitch, yaw])


def rotation_matrix(q):
    """The 3x3 rotation matrix of the unit quaternion ``q = (x, y, z, w)`` (body to world)."""
    x, y, z, w = q
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                     [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                     [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])
