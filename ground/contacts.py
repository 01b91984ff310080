"""Contact schedule: when the ground can downlink fixes and uplink frames. Pure logic.

Two modes (the scenario's ``ground.contacts.mode``):

* cadence: one contact per ``mean_interval`` on average. Contact k starts at
  ``start + (k + 1) * mean_interval + U(-jitter, +jitter)`` (uniform jitter drawn from the
  numpy Generator passed in; jittering a fixed grid keeps the long-run mean interval exact
  instead of letting it random-walk), and lasts ``duration``.
* stations: a contact while a spacecraft is above a station's elevation mask. The
  elevation of a GCRF position seen from a WGS84 station is computed in ITRF
  (``interfaces.astro.frames.gcrf_to_itrf_matrix``, IAU 2006/2000A via pyerfa) against the
  geodetic up direction; mask crossings are refined by linear interpolation of the
  elevation between trajectory samples (sample every <= 30 s for ~1 s accuracy).

Times are integers in ns (UTC ns since 1970 for station geometry; any origin for cadence).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from interfaces.astro import frames
from interfaces.scenario_config import Contacts, Station
from interfaces.timeutil import NS_PER_S


__all__ = ["Contact", "GroundStation", "cadence_contacts", "elevation_rad", "station_contacts",
           "contacts_from_config"]


@dataclass(frozen=True, slots=True)
class Contact:
    """One contact window ``[start_ns, end_ns]`` with a station name ('cadence' in cadence mode)."""

    start_ns: int
    end_ns: int
    station: str
    max_elevation_rad: float = float("nan")

    @property
    def duration_s(self) -> float:
        return (self.end_ns - self.start_ns) / NS_PER_S


@dataclass(frozen=True, slots=True)
class GroundStation:
    """A ground station: WGS84 geodetic latitude/longitude (rad), height (m), elevation mask (rad)."""

    name: str
    lat_rad: float
    lon_rad: float
    alt_m: float
    min_elevation_rad: float

    @classmethod
    def from_config(cls, cfg: Station) -> "GroundStation":
        """From a scenario entry (``ground.contacts.stations[k]``: name, lat_deg, lon_deg, alt_km,
        min_elevation_deg)."""
        return cls(cfg.name, math.radians(cfg.lat_deg), math.radians(cfg.lon_deg), 1000.0 * cfg.alt_km,
                   math.radians(cfg.min_elevation_deg))

    def r_itrf_m(self) -> np.ndarray:
        return np.asarray(frames.geodetic_to_itrf(self.lat_rad, self.lon_rad, self.alt_m), dtype=float)

    def up_itrf(self) -> np.ndarray:
        """Geodetic up (ellipsoid normal) unit vector, ITRF."""
        cl = math.cos(self.lat_rad)
        return np.array([cl * math.cos(self.lon_rad), cl * math.sin(self.lon_rad), math.sin(self.lat_rad)])


def cadence_contacts(start_ns: int, end_ns: int, mean_interval_s: float, jitter_s: float, duration_s: float,
                     rng: np.random.Generator, station: str = "cadence") -> list[Contact]:
    """Contacts starting in ``(start_ns, end_ns]`` on a jittered regular grid (see module doc).

    Raises ValueError if the jitter could make contacts overlap
    (``2 * jitter + duration > mean_interval``) or on non-positive interval.
    """
    if mean_interval_s <= 0 or duration_s < 0 or jitter_s < 0:
        raise ValueError("mean_interval_s must be > 0, duration_s and jitter_s >= 0")
    if 2.0 * jitter_s + duration_s > mean_interval_s:
        raise ValueError("jitter too large: contacts could overlap (need 2*jitter + duration <= interval)")
    span_s = (end_ns - start_ns) / NS_PER_S
    n = int(math.floor(span_s / mean_interval_s + 1.0)) + 1
    k = np.arange(1, n + 1)
    jitter = rng.uniform(-jitter_s, jitter_s, size=n)
    starts = start_ns + np.round((k * mean_interval_s + jitter) * NS_PER_S).astype(np.int64)
    dur_ns = int(round(duration_s * NS_PER_S))
    keep = (starts > start_ns) & (starts <= end_ns)
    return [Contact(int(s), int(s) + dur_ns, station) for s in starts[keep]]


def elevation_rad(station: GroundStation, r_itrf_m) -> np.ndarray:
    """Elevation (rad) of ITRF positions (..., 3) seen from the station (geodetic horizon)."""
    rho = np.asarray(r_itrf_m, dtype=float) - station.r_itrf_m()
    dist = np.linalg.norm(rho, axis=-1)
    return np.arcsin(np.clip(rho @ station.up_itrf() / dist, -1.0, 1.0))


def _crossing_ns(t0, t1, e0, e1, mask):
    """Linear interpolation of the time where the elevation crosses the mask."""
    if e1 == e0:
        return int(t0)
    f = (mask - e0) / (e1 - e0)
    return int(round(t0 + f * (t1 - t0)))


def station_contacts(stations, t_utc_ns, r_gcrf_m, min_duration_s: float = 0.0, eop=None) -> list[Contact]:
    """Visibility windows of one spacecraft from each station, sorted by start time.

    Parameters
    ----------
    stations : iterable of GroundStation
    t_utc_ns : array_like of int, shape (N,)
        Sample times, increasing (UTC ns since 1970).
    r_gcrf_m : array_like, shape (N, 3)
        Spacecraft positions (m), GCRF.
    min_duration_s : float
        Drop windows shorter than this.
    eop : EarthOrientationTable, optional
        Passed to ``gcrf_to_itrf_matrix``.

    Windows open at the start or end of the samples are clipped to the sample span.
    """
    t = np.asarray(t_utc_ns, dtype=np.int64).reshape(-1)
    r = np.asarray(r_gcrf_m, dtype=float).reshape(-1, 3)
    if t.shape[0] != r.shape[0]:
        raise ValueError("t_utc_ns and r_gcrf_m must have the same length")
    if t.shape[0] < 2 or np.any(np.diff(t) <= 0):
        raise ValueError("need at least two samples in increasing time order")
    m = np.asarray(frames.gcrf_to_itrf_matrix(t, eop)).reshape(-1, 3, 3)
    r_itrf = np.einsum("nij,nj->ni", m, r)
    out = []
    for st in stations:
        el = elevation_rad(st, r_itrf)
        above = el >= st.min_elevation_rad
        edges = np.flatnonzero(np.diff(above.astype(np.int8)))
        starts = [0] if above[0] else []
        ends = []
        for j in edges:
            if not above[j]:      # rising between j and j+1
                starts.append(j + 1)
            else:                 # setting between j and j+1
                ends.append(j)
        if above[-1]:
            ends.append(len(t) - 1)
        for s, e in zip(starts, ends):
            s_ns = int(t[s]) if s == 0 and above[0] else _crossing_ns(t[s - 1], t[s], el[s - 1], el[s],
                                                                     st.min_elevation_rad)
            e_ns = int(t[e]) if e == len(t) - 1 else _crossing_ns(t[e], t[e + 1], el[e], el[e + 1],
                                                                   st.min_elevation_rad)
            if (e_ns - s_ns) / NS_PER_S >= min_duration_s:
                out.append(Contact(s_ns, e_ns, st.name, float(el[s:e + 1].max())))
    return sorted(out, key=lambda c: (c.start_ns, c.station))


def contacts_from_config(cfg: Contacts, start_ns: int, end_ns: int, rng: np.random.Generator,
                         t_utc_ns=None, r_gcrf_m=None) -> list[Contact]:
    """Contacts for a scenario ``ground.contacts`` section (``mode: cadence | stations``).

    Stations mode needs the spacecraft's sampled trajectory (``t_utc_ns``, ``r_gcrf_m``).
    """
    if cfg.mode == "cadence":
        return cadence_contacts(start_ns, end_ns, 60.0 * cfg.mean_interval_min, 60.0 * cfg.jitter_min,
                                60.0 * cfg.duration_min, rng)
    if t_utc_ns is None or r_gcrf_m is None:
        raise ValueError("stations mode needs the spacecraft trajectory")
    stations = [GroundStation.from_config(s) for s in cfg.stations]
    return [c for c in station_contacts(stations, t_utc_ns, r_gcrf_m)
            if c.end_ns >= start_ns and c.start_ns <= end_ns]
