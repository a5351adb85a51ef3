"""The circular restricted three-body problem's equations (compiled): the rotating-frame
right-hand side and the reduced Jacobi constant, in the nondimensional units of
core/threebody.py (which propagates the released payload with them).
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit

from .jitarg import RightHandSide

# parameter vector (nondimensional)
_N = 0      # rotation rate n
_C = 1      # planet-barycentre distance c
_D = 2      # planet-Sun distance a
_MUS = 3    # Sun's GM
_MUP = 4    # planet's GM (1 in these units)


@njit(cache=True)
def crtbp_rhs(t, y, q):
    """d/dt of [rho, rho'] in the planet-centred rotating frame (nondimensional q)."""
    out = np.empty(6)
    crtbp_rhs_into(t, y, q, q, q, out)
    return out


@njit(cache=True, error_model="numpy", _nrt=False)
def crtbp_rhs_into(t, y, q, unused_b, unused_c, out):
    """``crtbp_rhs`` written into ``out``: the right-hand side the solver seam integrates (args q
    and two unused)."""
    n = q[_N]
    x, yy, z = y[0], y[1], y[2]
    vx, vy, vz = y[3], y[4], y[5]
    r2 = x * x + yy * yy + z * z
    r3 = r2 * math.sqrt(r2)
    sx = x + q[_D]
    s2 = sx * sx + yy * yy + z * z
    s3 = s2 * math.sqrt(s2)
    mus = q[_MUS]
    mup = q[_MUP]
    out[0] = vx
    out[1] = vy
    out[2] = vz
    out[3] = 2.0 * n * vy + n * n * (x + q[_C]) - mup * x / r3 - mus * sx / s3
    out[4] = -2.0 * n * vx + n * n * yy - mup * yy / r3 - mus * yy / s3
    out[5] = -mup * z / r3 - mus * z / s3


RHS = RightHandSide(crtbp_rhs_into)


@njit(cache=True)
def jacobi_reduced(y, q):
    """C - n^2 c^2 - 2 mu_s / a (nondimensional), written without cancellation."""
    n = q[_N]
    c = q[_C]
    d = q[_D]
    x, yy, z = y[0], y[1], y[2]
    r = math.sqrt(x * x + yy * yy + z * z)
    s = math.sqrt((x + d) ** 2 + yy * yy + z * z)
    # 1/s - 1/d = (d - s)/(d s), d - s = -(2 d x + r^2)/(d + s)
    sun = -(2.0 * d * x + r * r) / ((d + s) * d * s)
    v2 = y[3] * y[3] + y[4] * y[4] + y[5] * y[5]
    return n * n * (x * x + yy * yy + 2.0 * c * x) + 2.0 * q[_MUS] * sun + 2.0 * q[_MUP] / r - v2
