"""SO(2): planar rotations. ``exp`` maps an angle to its 2x2 rotation, ``log`` back."""

import numpy as np

from . import _checks


def exp(theta):
    """Rotation matrices of angles.

    Parameters
    ----------
    theta : (...) float array, radians

    Returns
    -------
    R : (..., 2, 2) float array, ``[[cos, -sin], [sin, cos]]``
    """
    theta = _checks.scalar_batch(theta, "theta")
    c, s = np.cos(theta), np.sin(theta)
    return np.stack([np.stack([c, -s], -1), np.stack([s, c], -1)], -2)


def log(R):
    """Principal angle in (-pi, pi] of the rotation part of 2x2 matrices with det > 0.

    Works for any 2x2 linear map with positive determinant: the angle is that of its
    polar rotation, read with atan2 so it is accurate everywhere.
    """
    R = _checks.batch(R, (2, 2), "R")
    if np.any(_checks.det(R) <= 0):
        raise ValueError("R: det <= 0 (a reflection or a collapse) has no rotation angle")
    theta = np.arctan2(R[..., 1, 0] - R[..., 0, 1], R[..., 0, 0] + R[..., 1, 1])
    # atan2(-0.0, negative) is -pi; the half turn is reported as +pi, inside (-pi, pi].
    return np.where(theta <= -np.pi, np.pi, theta)
