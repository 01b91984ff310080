"""Environment data context: Earth orientation nodes, Sun/Moon tables, atmosphere, calendar.

One context per run epoch, built once and handed to the force models (no module globals).
Node tables grow lazily (in blocks of 2 days) as later times are requested and are kept
across propagate calls, so repeated short calls cost no re-initialisation.
"""
from __future__ import annotations

import numpy as np

from interfaces.astro import frames
from interfaces.astro import timescales as ts
from sim.environment.ephemeris import sun_moon_nodes

NODE_STEP_S = 3600.0
_BLOCK_NODES = 48


class EnvironmentContext:
    """Time-dependent environment data for one run epoch.

    Parameters
    ----------
    epoch_utc_ns : int
        Run epoch, POSIX UTC nanoseconds. Times inside the run are SI seconds since it (UTC
        treated as uniform: no leap second inside a run).
    eop : EarthOrientationTable, optional
        DUT1 / polar motion; default none (UT1 = UTC, no polar motion).
    """

    def __init__(self, epoch_utc_ns: int, eop: ts.EarthOrientationTable | None = None,
                 node_step_s: float = NODE_STEP_S):
        self.epoch_utc_ns = int(epoch_utc_ns)
        self.node_step_s = float(node_step_s)
        self.eo = frames.EarthOrientationNodes(self.epoch_utc_ns, self.node_step_s, eop, _BLOCK_NODES)
        self.eph = np.zeros((0, 12))
        jd1, jd2 = ts.utc_jd(self.epoch_utc_ns)
        # [node step, UT1 JD1 - J2000, UT1 JD2] (UT1 = UTC at the epoch; DUT1 from the nodes)
        self.eo_s = np.array([self.node_step_s, float(jd1) - ts.JD_J2000, float(jd2)])
        # calendar of the epoch for NRLMSISE-00: day of year (1-based), UT seconds of day, year length
        days = self.epoch_utc_ns // (86400 * 10**9)
        sod = (self.epoch_utc_ns - days * 86400 * 10**9) / 1e9
        d64 = np.datetime64(int(days), "D")
        year_start = d64.astype("datetime64[Y]").astype("datetime64[D]")
        next_year = (d64.astype("datetime64[Y]") + 1).astype("datetime64[D]")
        self.epoch_doy = float((d64 - year_start).astype(int) + 1)
        self.epoch_sod_s = float(sod)
        self.year_days = float((next_year - year_start).astype(int))

    def ensure(self, t_end_s: float) -> None:
        """Extend node tables to cover [0, t_end_s]."""
        self.eo.ensure(t_end_s)
        n = self.eo.n_nodes
        if self.eph.shape[0] < n:
            rows = sun_moon_nodes(self.epoch_utc_ns, self.eph.shape[0], n, self.node_step_s)
            self.eph = np.concatenate([self.eph, rows])

    def sun_gcrf_m(self, t_s: float) -> np.ndarray:
        """Geocentric Sun position (m, GCRF) at ``t_s`` from the node table."""
        from sim.environment.ephemeris import body_position
        self.ensure(t_s)
        out = np.empty(3)
        body_position(float(t_s), self.eph, self.node_step_s, 0, out)
        return out

    def moon_gcrf_m(self, t_s: float) -> np.ndarray:
        """Geocentric Moon position (m, GCRF) at ``t_s`` from the node table."""
        from sim.environment.ephemeris import body_position
        self.ensure(t_s)
        out = np.empty(3)
        body_position(float(t_s), self.eph, self.node_step_s, 6, out)
        return out
