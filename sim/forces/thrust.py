"""Constant thrust along a fixed direction of the spacecraft's own RSW frame, with mass flow.

a = F/m (d_R R + d_S S + d_W W), with R = r/|r|, W = r×v/|r×v|, S = W×R (GCRF) and
d = (d_R, d_S, d_W) a unit vector in RSW: ±R, ±S or ±W for a nominal firing (d = sign e_axis,
bit-identical to scaling one axis), tilted by the thruster's pointing error otherwise;
dm/dt = -F/(Isp g0). Units SI (N, s, kg). The direction follows the instantaneous state
(a steered burn).
"""
from __future__ import annotations

import math

import numba as nb


@nb.njit(cache=True)
def accel_thrust(r, v, mass_kg, d_r, d_s, d_w, thrust_n, out):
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
    sx = wy * rz - wz * ry
    sy = wz * rx - wx * rz
    sz = wx * ry - wy * rx
    k = thrust_n / mass_kg
    out[0] = k * (d_r * rx + d_s * sx + d_w * wx)
    out[1] = k * (d_r * ry + d_s * sy + d_w * wy)
    out[2] = k * (d_r * rz + d_s * sz + d_w * wz)
