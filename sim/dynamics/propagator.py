"""Truth-orbit propagator: the public API the simulator component calls.

State ``y = [x, y, z (m), vx, vy, vz (m/s), mass (kg)]`` in GCRF. Time ``t_s`` is SI seconds since
the run epoch ``epoch_utc_ns``; UTC is treated as uniform over a run (a leap second inside a run
is not represented: it would shift Earth orientation by 1 s of rotation, ~460 m at the equator).

Force models come from the scenario's ``force_model`` section (see ``scenarios/*.yaml``), the
integrator settings from ``integrator``, both as the typed, validated sections of
``interfaces.scenario_config`` (the one place their values are checked):

- ``gravity``: ``{model: egm96, degree, order}`` (EGM96 spherical harmonics in ITRF, shipped file
  up to 36×36) or ``{model: j2, mu_m3_s2, j2, re_m, axis: gcrf_z}`` (point mass + J2 about GCRF z);
- ``drag``: ``null`` or ``{model: nrlmsise00, f107_sfu, f107a_sfu, ap, ap_mode: three_hourly|daily}``;
- ``srp``: ``null`` or ``{p_1au_n_m2, shadow: conical}``;
- ``third_body``: ``{sun: bool, moon: bool}``;
- ``earth_orientation``: absent or ``{source: none}`` (UT1 = UTC, no polar motion) or
  ``{source: iers}`` (IERS finals2000A, :func:`sim.environment.context.earth_orientation_table`);
- ``integrator``: ``{rtol, atol_m}``; the velocity tolerance is ``atol_m / 1000 s`` and the mass
  tolerance 1e-9 kg (the mass rate is piecewise constant, so it never limits the step).

Earth orientation: IAU 2006/2000A (``interfaces.astro.frames``); UT1 = UTC and no polar motion
unless ``earth_orientation`` or an ``eop`` table says otherwise.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from interfaces.astro.constants import (AU_M, G0_M_S2, MU_MOON_M3_S2, MU_SUN_M3_S2,
                                        OMEGA_EARTH_RAD_S, R_SUN_M, WGS84_A_M, WGS84_F)
from interfaces.astro.timescales import EarthOrientationTable
from interfaces.scenario_config import Egm96Gravity, ForceModel, Integrator, J2Gravity
from sim.environment.atmosphere import Nrlmsise00
from sim.environment.context import EnvironmentContext
from sim.environment.ephemeris import body_position
from sim.environment.shadow import sunlit_fraction
from sim.forces import composite as cp
from sim.forces.gravity import GravityField
from sim.dynamics.integrator import integrate_calls, sun_and_lit

MAX_STEPS = 5_000_000


@dataclass(frozen=True)
class SpacecraftPhysical:
    """Cannonball properties: mass (kg, initial; the state carries the current mass), areas (m^2)."""

    mass_kg: float
    drag_area_m2: float
    cd: float
    srp_area_m2: float
    cr: float


@dataclass(frozen=True)
class ThrustSpec:
    """Constant thrust over one propagate() call along ±R/±S/±W of the spacecraft's own RSW frame."""

    axis: int          # 0 = R, 1 = S, 2 = W
    sign: int          # +1 or -1
    thrust_n: float
    isp_s: float
    #: actual unit vector in RSW (a pointing error); None: exactly sign * e_axis
    direction_rsw: tuple[float, float, float] | None = None


class Propagator:
    """Numerical propagator of one spacecraft with the scenario force model.

    Parameters
    ----------
    force_model : interfaces.scenario_config.ForceModel
    integrator : interfaces.scenario_config.Integrator
        The scenario's sections, typed and already validated (module docstring).
    epoch_utc_ns : int
        Run epoch, POSIX UTC nanoseconds.
    physical : SpacecraftPhysical
    eop : EarthOrientationTable, optional
        UT1-UTC and polar motion (e.g. ``EarthOrientationTable.from_finals2000a(path)``);
        default none: UT1 = UTC, no polar motion. Only without ``env``.
    env : EnvironmentContext, optional
        A shared environment context of the same epoch (the composition builds one per run
        for both spacecraft); default: this propagator builds its own from ``eop``, else from
        ``force_model.earth_orientation``.
    """

    def __init__(self, force_model: ForceModel, integrator: Integrator, epoch_utc_ns: int,
                 physical: SpacecraftPhysical, eop: EarthOrientationTable | None = None,
                 env: EnvironmentContext | None = None):
        self.physical = physical
        self.epoch_utc_ns = int(epoch_utc_ns)
        if env is None:
            env = (EnvironmentContext(self.epoch_utc_ns, eop) if eop is not None
                   else EnvironmentContext.from_force_model(self.epoch_utc_ns, force_model))
        elif eop is not None:
            raise ValueError("Propagator: give the Earth-orientation table to the environment context, not both")
        elif env.epoch_utc_ns != self.epoch_utc_ns:
            raise ValueError("Propagator: the environment context has another epoch")
        self.env = env
        self.rtol = integrator.rtol
        atol_m = integrator.atol_m
        self.atol = np.array([atol_m] * 3 + [atol_m * 1e-2] * 3 + [1e-9])

        fp = np.zeros(cp.P_SIZE)
        codes = []
        cnm = snm = np.zeros((2, 2))
        n_scratch = 4
        grav = force_model.gravity
        if isinstance(grav, Egm96Gravity):
            field = GravityField(grav.degree, grav.order)
            cnm, snm = field.cnm, field.snm
            fp[cp.P_GM], fp[cp.P_RADIUS] = field.gm_m3_s2, field.radius_m
            fp[cp.P_NMAX], fp[cp.P_MMAX] = grav.degree, grav.order
            n_scratch = grav.degree + 3
            codes.append(cp.M_HARMONIC)
            self.mu_m3_s2 = field.gm_m3_s2
        elif isinstance(grav, J2Gravity):  # axis: gcrf_z, the only one the config admits
            fp[cp.P_MU_J2], fp[cp.P_J2], fp[cp.P_RE_J2] = grav.mu_m3_s2, grav.j2, grav.re_m
            codes.append(cp.M_J2)
            self.mu_m3_s2 = fp[cp.P_MU_J2]
        else:  # pragma: no cover - the typed config admits no other model
            raise TypeError(f"gravity model {grav!r}")

        drag = force_model.drag
        atm_cfg = dict(f107_sfu=150.0, f107a_sfu=150.0, ap=15.0, ap_mode="three_hourly")
        if drag is not None:
            atm_cfg = dict(f107_sfu=drag.f107_sfu, f107a_sfu=drag.f107a_sfu, ap=drag.ap, ap_mode=drag.ap_mode)
            codes.append(cp.M_DRAG)
        self.atmosphere = Nrlmsise00(**atm_cfg)
        self.drag_enabled = drag is not None
        fp[cp.P_CDA] = physical.cd * physical.drag_area_m2
        fp[cp.P_OMEGA_E] = OMEGA_EARTH_RAD_S
        fp[cp.P_DOY0], fp[cp.P_SOD0] = self.env.epoch_doy, self.env.epoch_sod_s
        fp[cp.P_YEAR_DAYS] = self.env.year_days
        fp[cp.P_WGS_A], fp[cp.P_WGS_F] = WGS84_A_M, WGS84_F

        srp = force_model.srp
        fp[cp.P_P1AU], fp[cp.P_AU] = 4.56e-6, AU_M
        fp[cp.P_R_EARTH_SHADOW], fp[cp.P_R_SUN] = WGS84_A_M, R_SUN_M
        if srp is not None:  # shadow: conical, the only one the config admits
            fp[cp.P_P1AU] = srp.p_1au_n_m2
            codes.append(cp.M_SRP)
        fp[cp.P_CRA] = physical.cr * physical.srp_area_m2

        tb = force_model.third_body
        codes += [code for on, code in ((tb.sun, cp.M_SUN), (tb.moon, cp.M_MOON)) if on]
        fp[cp.P_MU_SUN], fp[cp.P_MU_MOON] = MU_SUN_M3_S2, MU_MOON_M3_S2
        fp[cp.P_NODE_STEP] = self.env.node_step_s

        self.codes = np.array(codes, dtype=np.int64)
        self._fp = fp
        self._cnm = np.ascontiguousarray(cnm)
        self._snm = np.ascontiguousarray(snm)
        self._vv = np.zeros((n_scratch, n_scratch))
        self._ww = np.zeros((n_scratch, n_scratch))
        self._scr = np.zeros(cp.SCRATCH_SHAPE)   # the force function's 3-vectors (one thread at a time, as vv/ww)
        #: Samples from DOP853's 7th-order dense output in every step (3 more force evaluations
        #: per step with samples) instead of the Hermite polynomial of the step ends
        #: (``sim.dynamics.integrator``); the steps and the end state are the same either way.
        self.dense_samples = False
        self.n_fev = 0          # force evaluations over the life of this object
        self.n_steps = 0
        self.n_events = 0

    def propagate(self, t0_s: float, y0: np.ndarray, t1_s: float,
                  sample_times_s: np.ndarray | None = None,
                  thrust: ThrustSpec | None = None) -> tuple[np.ndarray, np.ndarray]:
        """Integrate from ``t0_s`` to ``t1_s`` (s since the epoch, ``t1_s >= t0_s``).

        Parameters
        ----------
        t0_s, t1_s : float
            Start and end (SI s since ``epoch_utc_ns``; UTC treated as uniform over the run).
        y0 : ndarray, shape (7,)
            [r (m), v (m/s), mass (kg)] in GCRF at ``t0_s``.
        sample_times_s : ndarray, optional
            Times in [t0_s, t1_s] (any order) at which states are wanted: filled from the
            step containing them, by the degree-8 Hermite polynomial of its ends and the
            previous step's start, or by the 7th-order dense output where that is not
            available (``sim.dynamics.integrator``; both far more accurate than the steps).
        thrust : ThrustSpec, optional
            Constant thrust over the whole call (switch on/off by splitting calls).

        Returns
        -------
        y1 : ndarray, shape (7,)
        samples : ndarray, shape (n, 7) (n = 0 without sample times)

        Deterministic: identical calls give identical results (no state is carried between
        calls except cached Earth-orientation and ephemeris nodes, which are exact functions of
        time). Splitting [t0, t1] at other points changes results at the integration-error level.
        """
        call = self._setup(t0_s, y0, t1_s, sample_times_s, thrust)
        if isinstance(call, tuple):
            return call
        return run_calls([call])[0]

    def _setup(self, t0_s, y0, t1_s, sample_times_s, thrust):
        """Check a propagation and prepare its compiled call (:class:`_Call`); ``(y1, samples)``
        directly when there is nothing to integrate (``t1_s == t0_s``)."""
        t0 = float(t0_s)
        t1 = float(t1_s)
        y = np.array(y0, dtype=float).reshape(-1)
        if y.shape != (7,) or not np.all(np.isfinite(y)):
            raise ValueError("propagate: y0 must be 7 finite numbers [r, v, mass]")
        if y[6] <= 0:
            raise ValueError("propagate: mass must be > 0")
        if not (t1 >= t0) or t0 < 0:
            raise ValueError(f"propagate: need 0 <= t0_s <= t1_s (got {t0}, {t1})")
        if sample_times_s is None:
            st = np.zeros(0)
        else:
            st = np.asarray(sample_times_s, dtype=float).reshape(-1)
        if st.size and (st.min() < t0 or st.max() > t1):
            raise ValueError("propagate: sample_times_s must lie in [t0_s, t1_s]")
        if st.size > 1 and not bool(np.all(st[1:] >= st[:-1])):
            order = np.argsort(st, kind="stable").astype(np.int64)
        else:
            # already in order (the truth's samples always are): the stable order is the
            # identity; numpy's sort releases the GIL, and a worker thread (the truth's
            # work-ahead) then waits ~1 ms to get it back from a busy main thread
            order = np.arange(st.size, dtype=np.int64)
        st_sorted = np.ascontiguousarray(st[order])
        samples = np.zeros((st.size, 7))
        fp = self._fp.copy()
        if thrust is not None:
            if thrust.axis not in (0, 1, 2) or thrust.sign not in (1, -1):
                raise ValueError("thrust: axis must be 0/1/2 and sign +1/-1")
            if not (thrust.thrust_n >= 0 and thrust.isp_s > 0):
                raise ValueError("thrust: thrust_n must be >= 0 and isp_s > 0")
            fp[cp.P_THRUST_N] = thrust.thrust_n
            fp[cp.P_MDOT] = thrust.thrust_n / (thrust.isp_s * G0_M_S2)
            fp[cp.P_AXIS] = thrust.axis
            fp[cp.P_SIGN] = thrust.sign
            d = [0.0, 0.0, 0.0]
            d[thrust.axis] = float(thrust.sign)
            if thrust.direction_rsw is not None:
                d = [float(x) for x in thrust.direction_rsw]
                if not abs(math.sqrt(d[0] ** 2 + d[1] ** 2 + d[2] ** 2) - 1.0) < 1e-9:
                    raise ValueError("thrust: direction_rsw must be a unit vector")
            fp[cp.P_DIR_R], fp[cp.P_DIR_S], fp[cp.P_DIR_W] = d
        if t1 == t0:
            samples[:] = y
            return y, samples
        self.env.ensure(t1)
        # segments: UTC days when drag is on (integer day of year in NRLMSISE-00), else one
        bounds = [t0]
        if self.drag_enabled:
            sod0 = self.env.epoch_sod_s
            k = int(np.floor((sod0 + t0) / 86400.0)) + 1
            while k * 86400.0 - sod0 < t1:
                bounds.append(k * 86400.0 - sod0)
                k += 1
        bounds.append(t1)
        b = np.array(bounds)
        day_index = np.floor((self.env.epoch_sod_s + b[:-1]) / 86400.0 + 1e-12)
        # the samples of [bounds[k], bounds[k+1]] (both ends: one on a bound is filled by both)
        lo = np.searchsorted(st_sorted, b[:-1], side="left").astype(np.int64)
        hi = np.searchsorted(st_sorted, b[1:], side="right").astype(np.int64)
        return _Call(self, b, day_index, lo, hi, y, st_sorted, order, samples, fp)

    def kernel_env(self, fp: np.ndarray | None = None) -> tuple:
        """The argument tuple of the compiled force function (``sim.forces.composite.derivative``)
        and of the integrator: models, parameters ``fp`` (default: this propagator's, no
        thrust), gravity coefficients and scratch, Earth-orientation and ephemeris node tables
        (as far as :meth:`EnvironmentContext.ensure` has extended them), atmosphere buffers."""
        atm = self.atmosphere
        return (self.codes, self._fp if fp is None else fp, self._cnm, self._snm, self._vv, self._ww,
                self.env.eo.c2i, self.env.eo.w, self.env.eo.dut1, self.env.eo_s, self.env.eph,
                atm.fn, atm.buf, atm.out, atm.n, self._scr)

    def illumination(self, t_s: float, r_gcrf_m: np.ndarray) -> tuple[float, np.ndarray]:
        """Sunlit fraction (1 full sunlight, 0 umbra; conical shadow) and the unit vector from
        the spacecraft to the Sun (GCRF) at ``t_s``."""
        self.env.ensure(float(t_s))
        r = np.asarray(r_gcrf_m, dtype=float)
        r_sun = np.empty(3)
        body_position(float(t_s), self.env.eph, self.env.node_step_s, 0, r_sun)
        nu = sunlit_fraction(r, r_sun, self._fp[cp.P_R_EARTH_SHADOW], self._fp[cp.P_R_SUN])
        s = r_sun - r
        return float(nu), s / np.linalg.norm(s)

    def illumination_batch(self, t_s: np.ndarray, r_gcrf_m: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """:meth:`illumination` at many times at once: sunlit fractions (n,) and unit vectors
        spacecraft -> Sun (n, 3, GCRF) for times ``t_s`` (n,) and positions ``r_gcrf_m`` (n, 3);
        the same compiled Sun position and shadow function, one call for the batch."""
        t = np.ascontiguousarray(t_s, dtype=float)
        r = np.ascontiguousarray(r_gcrf_m, dtype=float)
        if t.size:
            self.env.ensure(float(t.max()))
        nu = np.empty(t.size)
        r_sun = np.empty((t.size, 3))
        sun_and_lit(t, r, self.env.eph, self.env.node_step_s, self._fp[cp.P_R_EARTH_SHADOW],
                    self._fp[cp.P_R_SUN], nu, r_sun)
        s = r_sun - r
        norm = np.sqrt(np.matmul(s[:, None, :], s[:, :, None])[:, 0])  # per-row BLAS dot: = np.linalg.norm(s[k])
        return nu, s / norm


@dataclass
class _Call:
    """One prepared propagation (:meth:`Propagator._setup`): the compiled call's arrays."""

    prop: Propagator
    bounds: np.ndarray        # integration restarts: t0, UTC midnights (drag on), t1 (s)
    day_index: np.ndarray     # P_DAY_INDEX over each [bounds[k], bounds[k+1]]
    lo: np.ndarray            # samples of that interval: sorted[lo[k]:hi[k]]
    hi: np.ndarray
    y0: np.ndarray
    samp_t: np.ndarray        # sorted sample times
    order: np.ndarray         # their rows in samples
    samples: np.ndarray
    fp: np.ndarray            # parameters of this call (thrust, day index)
    y1: np.ndarray | None = None       # results, filled by run_calls
    counts: np.ndarray | None = None   # force evaluations, steps, events


def run_calls(calls: list) -> list[tuple[np.ndarray, np.ndarray]]:
    """Run prepared propagations (:meth:`Propagator._setup`), ``(y1, samples)`` for each, in
    one compiled call per NRLMSISE-00 switch setting (one for the truth's two spacecraft):
    the calls' results are those of running them one by one, and the worker thread of the
    truth's work-ahead gives up and retakes the GIL once, not once per spacecraft and UTC day
    (each retake waits ~1 ms for a busy main thread)."""
    out = {}
    groups: dict = {}
    for k, c in enumerate(calls):
        groups.setdefault(tuple(c.prop.atmosphere.options), []).append(k)
    for idx in groups.values():
        atm = calls[idx[0]].prop.atmosphere
        args = []
        for k in idx:
            c = calls[k]
            p = c.prop
            c.y1 = np.empty(7)
            c.counts = np.zeros(3, dtype=np.int64)
            args.append((c.bounds, c.day_index, c.lo, c.hi, c.y0, c.samp_t, c.order, c.samples, p.rtol, p.atol,
                         p.mu_m3_s2, p.kernel_env(c.fp), p.dense_samples, c.y1, c.counts))
        with atm.lock:
            atm.activate()
            integrate_calls(tuple(args), MAX_STEPS)
        for k in idx:
            c = calls[k]
            c.prop.n_fev += int(c.counts[0])
            c.prop.n_steps += int(c.counts[1])
            c.prop.n_events += int(c.counts[2])
            out[k] = (c.y1, c.samples)
    return [out[k] for k in range(len(calls))]


def propagate_together(jobs: list) -> list[tuple[np.ndarray, np.ndarray]]:
    """:meth:`Propagator.propagate` for several ``(propagator, t0_s, y0, t1_s, sample_times_s,
    thrust)`` at once: the same results as calling it for each in turn (the same compiled
    integration of each), in one compiled call (:func:`run_calls`). Propagators that share an
    environment context (the truth's two spacecraft) have it extended for all before any runs."""
    prepared = [prop._setup(t0, y0, t1, st, thrust) for prop, t0, y0, t1, st, thrust in jobs]
    todo = [c for c in prepared if not isinstance(c, tuple)]
    done = iter(run_calls(todo))
    return [c if isinstance(c, tuple) else next(done) for c in prepared]
