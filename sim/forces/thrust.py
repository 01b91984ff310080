"""Constant thrust along ±R, ±S or ±W of the spacecraft's own RSW frame, with mass flow.

a = sign F/m e_axis, with R = r/|r|, W = r×v/|r×v|, S = W×R (GCRF); dm/dt = -F/(Isp g0).
Units SI (N, s, kg). The direction follows the instantaneous state (a steered burn).
"""
from __future__ import annotations

import math

import numba as nb


@nb.njit(cache=True)
def accel_thrust(r, v, mass_kg, axis, sign, thrust_n, out):
    nr = math.sqrt(r[0] * r[0] + r[1] * r[1] + r[2] * r[2])
    rx = r[0] / nr
    ry = r[1] / nr
    rz = r[2] / nr
    hx = r[1] * v[2] - r[2] * v[1]
    hy = r[2] * v[0] - r[0] * v[2]
    hz = r[0] * v[1] - r[1] * v[0]
    nh = math.sqrt(hx * hx + hy * hy + hz * hz)
    wx = hx / nh
    wy = hy / nh
    wz = hz / nh
    if axis == 0:
        ex, ey, ez = rx, ry, rz
    elif axis == 2:
        ex, ey, ez = wx, wy, wz
    else:
        ex = wy * rz - wz * ry
        ey = wz * rx - wx * rz
        ez = wx * ry - wy * rx
    k = sign * thrust_n / mass_kg
    out[0] = k * ex
    out[1] = k * ey
    out[2] = k * ez
