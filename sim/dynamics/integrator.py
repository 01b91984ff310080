"""DOP853 (Dormand–Prince 8(5,3)) step loop compiled with numba, with dense output and
restarts at the discontinuities of the force model.

Method: Hairer, Nørsett & Wanner, *Solving ODEs I*, Sec. II.10 (DOP853); the tableau, error
estimator (3rd/5th-order embedded pair) and 7th-order dense-output coefficients are scipy's
(copied into :mod:`sim.dynamics.dop853_tableau`), so one step here equals one scipy DOP853 step.
Step control: factor = 0.9 err^(-1/8) clipped to [0.2, 10] (no growth right after a rejection).
Error norm: RMS over components of err / (atol + rtol max(|y_old|, |y_new|)).

Discontinuities: after each accepted step the discrete ``regime`` (e.g. sunlit / penumbra /
umbra) is compared with the tracked one; on a change the crossing of the boundary's
switching function is located on the dense output (bisection to 1e-6 s), the step is redone to
exactly that time and the integration restarts there.

Samples (``t_old < t_s < t_new``; a sample equal to ``t_new`` gets the step's end state
itself) come without new force evaluations from the degree-8 Hermite polynomial of the
position through the previous step's start, this step's start and its end (position,
velocity and acceleration at each: the states and the FSAL derivatives the steps already
have), the velocity from its derivative and the mass linear in time (exact: the mass rate
is constant over a call). The 7th-order dense output (3 more force evaluations) serves where
that polynomial is not available or not well conditioned: the first step of a call, a step
ending at a regime switch and the one after it (the derivative jumps there), and a step more
than 1 / :data:`HERMITE_MIN_PREV` times longer than the one before. Both interpolants agree
to ~0.3 mm and ~6 um/s on the validation orbit (EGM96 20x20: the high-degree terms, of
period ~280 s, limit any polynomial over a ~150 s step; on a two-body orbit the Hermite
error is ~1e-7 m), far below the truth's budget (numerical error < 0.1 m after a day; it
agrees with satkit to ~2 cm after a day with the same Earth orientation); the sampling never
changes the steps (``dense_only`` selects the dense output everywhere: the same trajectory).

Threads: the entry points called from Python (``integrate``, ``integrate_calls``,
``sun_and_lit``) release the GIL (``nogil``), so another thread's Python code runs while they
integrate (the simulator integrates ahead on a worker thread, ``tools/runtime/work_ahead.py``).
``integrate_calls`` runs several propagations (both spacecraft of a segment, every UTC day)
in one call: the worker gives the GIL up and waits to get it back from a busy main thread
once per segment, not once per spacecraft and day. They touch only the
arrays they are given; the one process-global state, NRLMSISE-00's Fortran switches and work
areas, is called under pymsis' lock, which ``Propagator.propagate`` holds around the whole
integration. The compiled code is the same with or without the GIL: the same bits.
"""
from __future__ import annotations

import math

import numba as nb
import numpy as np

from sim.dynamics import dop853_tableau as _dc
from sim.environment.ephemeris import body_position
from sim.environment.shadow import sunlit_fraction
from sim.forces.composite import P_DAY_INDEX, derivative, has_switches, regime, switch_g

N_STAGES = _dc.N_STAGES                # 12
A = np.ascontiguousarray(_dc.A)        # (16, 16), rows 13..15 dense-output stages
B = np.ascontiguousarray(_dc.B)        # (12,)
C = np.ascontiguousarray(_dc.C)        # (16,)
E3 = np.ascontiguousarray(_dc.E3)      # (13,)
E5 = np.ascontiguousarray(_dc.E5)      # (13,)
D = np.ascontiguousarray(_dc.D)        # (4, 16)

NY = 7
EVENT_TOL_S = 1e-6
#: Hermite sampling needs the previous step at least this long relative to the current one:
#: nodes closer than that make the polynomial ill-conditioned (the rounding of the ~1e-9 m
#: state values grows as (h / h_prev)^5: 1e-7 m at 0.25, 2e-5 m at 0.1 on a two-body orbit).
HERMITE_MIN_PREV = 0.3


@nb.njit(cache=True)
def _copy(dst, src):
    """``dst[:] = src`` for state vectors, as a plain loop: numba's slice assignment compiles a
    broadcasting check with its error text (~2 s of the cold-cache compile)."""
    for i in range(NY):
        dst[i] = src[i]


@nb.njit(cache=True)
def _stages(t, y, h, K, ystage, env, first, end):
    """Stages ``first .. end-1`` of the tableau: ``K[s] = f(t + C[s] h, y + h sum_j A[s, j] K[j])``."""
    codes, fp, cnm, snm, vv, ww, c2i, w, dut1, eo_s, eph, fn, buf, out, nbuf, scr = env
    for s in range(first, end):
        for i in range(NY):
            acc = 0.0
            for j in range(s):
                acc += A[s, j] * K[j, i]
            ystage[i] = y[i] + h * acc
        derivative(t + C[s] * h, ystage, K[s], codes, fp, cnm, snm, vv, ww, c2i, w, dut1, eo_s, eph,
                   fn, buf, out, nbuf, scr)


@nb.njit(cache=True)
def _rk_step(t, y, h, K, y_new, ystage, env):
    codes, fp, cnm, snm, vv, ww, c2i, w, dut1, eo_s, eph, fn, buf, out, nbuf, scr = env
    _stages(t, y, h, K, ystage, env, 1, N_STAGES)
    for i in range(NY):
        acc = 0.0
        for j in range(N_STAGES):
            acc += B[j] * K[j, i]
        y_new[i] = y[i] + h * acc
    derivative(t + h, y_new, K[N_STAGES], codes, fp, cnm, snm, vv, ww, c2i, w, dut1, eo_s, eph,
               fn, buf, out, nbuf, scr)


@nb.njit(cache=True)
def _error_norm(K, h, y, y_new, rtol, atol):
    e5 = 0.0
    e3 = 0.0
    for i in range(NY):
        sc = atol[i] + rtol * max(abs(y[i]), abs(y_new[i]))
        a5 = 0.0
        a3 = 0.0
        for j in range(N_STAGES + 1):
            a5 += E5[j] * K[j, i]
            a3 += E3[j] * K[j, i]
        e5 += (a5 / sc) ** 2
        e3 += (a3 / sc) ** 2
    if e5 == 0.0 and e3 == 0.0:
        return 0.0
    return abs(h) * e5 / math.sqrt((e5 + 0.01 * e3) * NY)


@nb.njit(cache=True)
def _dense(t, y, h, y_new, K, F, ystage, env):
    """Fill F (7, NY) with the dense-output coefficients of the step [t, t+h] (3 extra evals)."""
    _stages(t, y, h, K, ystage, env, N_STAGES + 1, 16)
    for i in range(NY):
        dyi = y_new[i] - y[i]
        F[0, i] = dyi
        F[1, i] = h * K[0, i] - dyi
        F[2, i] = 2.0 * dyi - h * (K[N_STAGES, i] + K[0, i])
        for r in range(4):
            acc = 0.0
            for j in range(16):
                acc += D[r, j] * K[j, i]
            F[3 + r, i] = h * acc


@nb.njit(cache=True)
def _dense_eval(t_old, h, y_old, F, t, out):
    x = (t - t_old) / h
    for i in range(NY):
        acc = 0.0
        for k in range(6, -1, -1):
            acc += F[k, i]
            if (6 - k) % 2 == 0:
                acc *= x
            else:
                acc *= 1.0 - x
        out[i] = acc + y_old[i]


@nb.njit(cache=True)
def _hermite3(t, h, t_p, y_p, f_p, y, f, y_new, f_new, Q):
    """Newton coefficients ``Q[j, i]`` (j = 0..8, i = 0..2) of the degree-8 Hermite polynomial of
    the position over three step ends, in the scaled time ``x = (s - t) / h`` of the step
    [t, t + h]: nodes x = 0, 1 and x_p = (t_p - t) / h < 0 (the previous step's start), each
    with position, velocity and acceleration (the state and the derivative the integrator
    already has: no force evaluation). Positions are taken relative to ``y(t)``, so the table
    works with displacements (~1e6 m), not the ~7e6 m of the state.

    Confluent divided differences (nodes in the order 0, 0, 0, 1, 1, 1, x_p, x_p, x_p):
    ``p[z_i, z_i] = p'(z_i)``, ``p[z_i, z_i, z_i] = p''(z_i) / 2``; scaled derivatives
    ``dp/dx = h v``, ``d2p/dx2 = h^2 a``. Error: ``p^(9)(xi) / 9! x^3 (x - 1)^3 (x - x_p)^3``
    (in scaled units), i.e. ``~ r (n h)^9 / 9! * O(1)`` for an orbit of mean motion n."""
    x_p = (t_p - t) / h
    z = np.empty(9)
    for k in range(3):
        z[k] = 0.0
        z[3 + k] = 1.0
        z[6 + k] = x_p
    col = np.empty(9)
    for i in range(3):
        # column j = 0 (values), overwritten in place column by column; Q[j] = the diagonal
        col[0] = 0.0
        col[1] = 0.0
        col[2] = 0.0
        col[3] = y_new[i] - y[i]
        col[4] = col[3]
        col[5] = col[3]
        col[6] = y_p[i] - y[i]
        col[7] = col[6]
        col[8] = col[6]
        Q[0, i] = col[0]
        for j in range(1, 9):
            # col[k] (k >= j) becomes p[z_{k-j} .. z_k], from the previous column, top down
            for k in range(8, j - 1, -1):
                if z[k] == z[k - j]:
                    # a confluent difference: the derivative of order j at that node (j <= 2)
                    node = k // 3
                    if j == 1:
                        d = h * (f[i] if node == 0 else (f_new[i] if node == 1 else f_p[i]))
                    else:
                        d = 0.5 * h * h * (f[3 + i] if node == 0 else (f_new[3 + i] if node == 1 else f_p[3 + i]))
                    col[k] = d
                else:
                    col[k] = (col[k] - col[k - 1]) / (z[k] - z[k - j])
            Q[j, i] = col[j]


@nb.njit(cache=True)
def _hermite3_eval(t, h, t_p, y, y_new, Q, s, out):
    """The state at time ``s`` in [t, t + h] from :func:`_hermite3`'s coefficients: position
    from the polynomial, velocity from its derivative, mass linear in time (constant thrust:
    the mass rate is constant over a step, so linear is exact)."""
    x = (s - t) / h
    x_p = (t_p - t) / h
    for i in range(3):
        p = Q[8, i]
        dp = 0.0
        for j in range(7, -1, -1):
            zj = 0.0 if j < 3 else (1.0 if j < 6 else x_p)
            dp = dp * (x - zj) + p
            p = p * (x - zj) + Q[j, i]
        out[i] = y[i] + p
        out[3 + i] = dp / h
    out[6] = y[6] + x * (y_new[6] - y[6])


@nb.njit(cache=True)
def _initial_step(t, y, f, rtol, atol, t_span, env):
    codes, fp, cnm, snm, vv, ww, c2i, w, dut1, eo_s, eph, fn, buf, out, nbuf, scr = env
    d0 = 0.0
    d1 = 0.0
    for i in range(NY):
        sc = atol[i] + rtol * abs(y[i])
        d0 += (y[i] / sc) ** 2
        d1 += (f[i] / sc) ** 2
    d0 = math.sqrt(d0 / NY)
    d1 = math.sqrt(d1 / NY)
    if d0 < 1e-5 or d1 < 1e-5:
        h0 = 1e-6
    else:
        h0 = 0.01 * d0 / d1
    h0 = min(h0, t_span)
    y1 = np.empty(NY)
    f1 = np.empty(NY)
    for i in range(NY):
        y1[i] = y[i] + h0 * f[i]
    derivative(t + h0, y1, f1, codes, fp, cnm, snm, vv, ww, c2i, w, dut1, eo_s, eph, fn, buf, out, nbuf, scr)
    d2 = 0.0
    for i in range(NY):
        sc = atol[i] + rtol * abs(y[i])
        d2 += ((f1[i] - f[i]) / sc) ** 2
    d2 = math.sqrt(d2 / NY) / h0
    if d1 <= 1e-15 and d2 <= 1e-15:
        h1 = max(1e-6, h0 * 1e-3)
    else:
        h1 = (0.01 / max(d1, d2)) ** (1.0 / 8.0)
    return min(100.0 * h0, h1, t_span)


@nb.njit(cache=True, nogil=True)
def integrate(t0, y0, t1, samp_t, samp_order, samp_out, rtol, atol, max_steps, h_first, env,
              dense_only=False):
    """Integrate y' = derivative(t, y) from t0 to t1 (> t0).

    ``samp_t`` sorted sample times in [t0, t1] (``samp_order`` their original indices);
    states are written to ``samp_out[samp_order[k]]``. ``dense_only``: every sample from the
    7th-order dense output (3 force evaluations per step with samples), not the Hermite
    polynomial of the step ends (see the module docstring); the steps are the same either way.
    Returns (y1, n_fev, n_steps, n_events).
    """
    codes, fp, cnm, snm, vv, ww, c2i, w, dut1, eo_s, eph, fn, buf, out, nbuf, scr = env
    K = np.zeros((16, NY))
    F = np.zeros((7, NY))
    Q = np.zeros((9, 3))
    t_p = t0
    y_p = np.empty(NY)          # the previous step's start: state and derivative there
    f_p = np.empty(NY)
    have_prev = False           # a previous step, with no regime switch since its start
    ystage = np.empty(NY)
    y = np.empty(NY)
    _copy(y, y0)
    y_new = np.empty(NY)
    yd = np.empty(NY)
    t = t0
    derivative(t, y, K[0], codes, fp, cnm, snm, vv, ww, c2i, w, dut1, eo_s, eph, fn, buf, out, nbuf, scr)
    f = np.empty(NY)
    _copy(f, K[0])
    nfev = 1
    n_samp = samp_t.shape[0]
    isamp = 0
    while isamp < n_samp and samp_t[isamp] <= t0:
        _copy(samp_out[samp_order[isamp]], y)
        isamp += 1
    switches = has_switches(codes)
    reg = 0
    if switches:
        reg = regime(t, y, codes, fp, eph)
    if h_first > 0.0:
        h_abs = min(h_first, t1 - t0)
    else:
        h_abs = _initial_step(t, y, f, rtol, atol, t1 - t0, env)
        nfev += 1
    rejected = False
    nsteps = 0
    nevents = 0
    while t < t1:
        if nsteps >= max_steps:
            raise RuntimeError("integrate: max_steps exceeded")
        h = h_abs
        if t + h >= t1 or (t1 - (t + h)) < 1e-9 * h:
            h = t1 - t
        _copy(K[0], f)
        _rk_step(t, y, h, K, y_new, ystage, env)
        nfev += N_STAGES
        err = _error_norm(K, h, y, y_new, rtol, atol)
        if err > 1.0:
            h_abs = h * max(0.2, 0.9 * err ** (-1.0 / 8.0))
            rejected = True
            continue
        if err == 0.0:
            factor = 10.0
        else:
            factor = min(10.0, 0.9 * err ** (-1.0 / 8.0))
        if rejected:
            factor = min(1.0, factor)
        rejected = False
        h_next = h * factor
        t_new = t + h
        if h == t1 - t:
            t_new = t1
        have_dense = False
        switched = False
        if switches:
            reg_new = regime(t_new, y_new, codes, fp, eph)
            if reg_new != reg:
                switched = True
                _dense(t, y, h, y_new, K, F, ystage, env)
                nfev += 3
                have_dense = True
                if reg == 0:
                    which = 0
                elif reg == 2:
                    which = 1
                elif reg_new == 0:
                    which = 0
                else:
                    which = 1
                g_a = switch_g(t, y, fp, eph, which)
                g_b = switch_g(t_new, y_new, fp, eph, which)
                ta = t
                tb = t_new
                n_bisect = 200
                if (g_b > 0.0) == (g_a > 0.0):
                    n_bisect = 0   # no sign change of this boundary: accept, adopt the new regime
                    reg = reg_new
                for _ in range(n_bisect):
                    if tb - ta <= EVENT_TOL_S:
                        break
                    tm = 0.5 * (ta + tb)
                    _dense_eval(t, h, y, F, tm, yd)
                    g_m = switch_g(tm, yd, fp, eph, which)
                    if (g_m > 0.0) == (g_a > 0.0):
                        ta = tm
                    else:
                        tb = tm
                if n_bisect > 0 and tb < t_new:
                    # redo the step up to the boundary (new-regime side of the bracket)
                    have_dense = False
                    h = tb - t
                    _copy(K[0], f)
                    _rk_step(t, y, h, K, y_new, ystage, env)
                    nfev += N_STAGES
                    t_new = tb
                if n_bisect > 0:
                    nevents += 1
                    if which == 0:
                        reg = 1 if reg == 0 else 0
                    else:
                        reg = 2 if reg == 1 else 1
        # samples inside (t, t_new]
        if isamp < n_samp and samp_t[isamp] <= t_new:
            # Hermite over this step and the previous one when the force was smooth over both
            # (no switch in either: a switch ends a step, so none since t_p) and the previous
            # step is not much shorter than this one; else the dense output
            hermite = have_prev and not switched and not dense_only and t - t_p >= HERMITE_MIN_PREV * h
            if samp_t[isamp] < t_new:
                if hermite:
                    _hermite3(t, h, t_p, y_p, f_p, y, f, y_new, K[N_STAGES], Q)
                elif not have_dense:
                    _dense(t, y, h, y_new, K, F, ystage, env)
                    nfev += 3
                    have_dense = True
            while isamp < n_samp and samp_t[isamp] <= t_new:
                if samp_t[isamp] == t_new:
                    _copy(samp_out[samp_order[isamp]], y_new)
                else:
                    if hermite:
                        _hermite3_eval(t, h, t_p, y, y_new, Q, samp_t[isamp], yd)
                    else:
                        _dense_eval(t, h, y, F, samp_t[isamp], yd)
                    _copy(samp_out[samp_order[isamp]], yd)
                isamp += 1
        # the start of this step is the next one's previous node, unless the regime switched
        # at its end (the derivative jumps there: a polynomial over both would straddle it)
        have_prev = not switched
        t_p = t
        _copy(y_p, y)
        _copy(f_p, f)
        t = t_new
        _copy(y, y_new)
        _copy(f, K[N_STAGES])
        h_abs = h_next
        nsteps += 1
    return y, nfev, nsteps, nevents


@nb.njit(cache=True)
def first_step(y, rtol, atol_r, mu):
    """First trial step (s) of a call: DOP853's local error scales as (h n)^9 r, so
    h ~ K / n (tol / r)^(1/8); K = 2 calibrated on the validation orbit (accepted steps there
    average ~150 s at rtol 1e-12, atol 1e-4 m), so a first step is rarely rejected. A function
    of the call's own inputs only, so identical calls stay identical."""
    rn = math.sqrt(y[0] * y[0] + y[1] * y[1] + y[2] * y[2])
    tol = atol_r + rtol * rn
    return 2.0 * math.sqrt(rn ** 3 / mu) * (tol / rn) ** 0.125


@nb.njit(cache=True, nogil=True)
def integrate_calls(calls, max_steps):
    """Several propagations in one compiled call (one release of the GIL for all of them).

    Each call is a tuple ``(bounds, day_index, lo, hi, y0, samp_t, samp_order, samp_out, rtol,
    atol, mu, env, dense_only, y_out, counts)``: it integrates from ``bounds[0]`` to
    ``bounds[-1]`` restarting at every inner bound (UTC midnights under drag) with the
    parameter ``P_DAY_INDEX`` set to ``day_index[k]`` over ``[bounds[k], bounds[k+1]]`` and the
    samples ``samp_t[lo[k]:hi[k]]`` (sorted, ``samp_order`` their rows in ``samp_out``); the
    end state goes to ``y_out``, force evaluations, steps and events are added to ``counts``.
    """
    for k in range(len(calls)):
        bounds, day_index, lo, hi, y0, samp_t, samp_order, samp_out, rtol, atol, mu, env, dense_only, y_out, \
            counts = calls[k]
        fp = env[1]
        y = y0
        for b in range(day_index.shape[0]):
            ta = bounds[b]
            tb = bounds[b + 1]
            if tb <= ta:
                continue
            fp[P_DAY_INDEX] = day_index[b]
            y, n1, n2, n3 = integrate(ta, y, tb, samp_t[lo[b]:hi[b]], samp_order[lo[b]:hi[b]], samp_out, rtol,
                                      atol, max_steps, first_step(y, rtol, atol[0], mu), env, dense_only)
            counts[0] += n1
            counts[1] += n2
            counts[2] += n3
        _copy(y_out, y)


@nb.njit(cache=True, nogil=True)
def sun_and_lit(t_s, r, eph, step_s, r_earth_m, r_sun_m, nu_out, sun_out):
    """Sun position (m, GCRF; Hermite node table) and sunlit fraction (conical shadow) at each
    time ``t_s[k]`` for the spacecraft at ``r[k]``: the illumination samples of a batch in one call."""
    for k in range(t_s.shape[0]):
        body_position(t_s[k], eph, step_s, 0, sun_out[k])
        nu_out[k] = sunlit_fraction(r[k], sun_out[k], r_earth_m, r_sun_m)
