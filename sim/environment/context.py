"""Environment data context: Earth orientation nodes, Sun/Moon tables, atmosphere, calendar.

One context per run epoch, built once and handed to the force models (no module globals).
Node tables grow lazily (in blocks of 2 days) as later times are requested and are kept
across propagate calls, so repeated short calls cost no re-initialisation.
"""
from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from interfaces.astro import frames
from interfaces.astro import timescales as ts
from sim.environment.ephemeris import sun_moon_nodes

if TYPE_CHECKING:
    from interfaces.scenario_config import ForceModel

NODE_STEP_S = 3600.0
_BLOCK_NODES = 48


EARTH_ORIENTATION_SOURCES = ("none", "iers")


def earth_orientation_table(source: str | None) -> ts.EarthOrientationTable | None:
    """The Earth-orientation table a scenario's ``force_model.earth_orientation.source`` names.

    ``none`` or absent (None): ``None`` (UT1 = UTC, no polar motion). ``iers``: the IERS
    ``finals2000A.all`` (Bulletin A: UT1-UTC and polar motion, daily, observed and predicted)
    that the ``astropy-iers-data`` package ships (optional extra ``[iers]``); the
    celestial-pole offsets dX/dY are not applied (~0.3 mas). The scenario loader has
    validated the source (``interfaces.scenario_config.EarthOrientation``); ValueError for
    anything else, or when the package is missing.
    """
    if source is None or source == "none":
        return None
    if source not in EARTH_ORIENTATION_SOURCES:
        raise ValueError(f"force_model.earth_orientation.source: {source!r} is not one of none, iers")
    try:
        import astropy_iers_data
    except ImportError:
        raise ValueError("force_model.earth_orientation.source: iers needs the astropy-iers-data package "
                         "(pip install -e '.[iers]')") from None
    return ts.EarthOrientationTable.from_finals2000a(astropy_iers_data.IERS_A_FILE)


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

    @classmethod
    def from_force_model(cls, epoch_utc_ns: int, force_model: "ForceModel") -> "EnvironmentContext":
        """The context of a scenario's typed ``force_model`` (its ``earth_orientation`` option)."""
        eo = force_model.earth_orientation
        return cls(epoch_utc_ns, earth_orientation_table(None if eo is None else eo.source))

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
