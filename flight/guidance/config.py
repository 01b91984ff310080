"""Typed guidance settings (scenario ``flight.guidance``) and the constants derived from them.

:class:`GuidanceConfig` is frozen: its field names are exactly the scenario keys, its
defaults the values the flight software flies without a ``guidance`` section. The
controller builds it in one place (``FlightController.__init__``) from whatever source the
scenario offers (today the raw mapping, later the typed scenario). Derived quantities in SI
units (seconds, metres, radians, nanoseconds) are properties, so every phase converts the
same way.
"""
from __future__ import annotations

import enum
import math
from dataclasses import dataclass
from typing import Any, Mapping

from interfaces.timeutil import NS_PER_S

#: One day (s, ns): the scenario gives phase horizons in days.
DAY_S = 86400.0
DAY_NS = 86_400 * NS_PER_S


class ECorMode(enum.Enum):
    """How e_cor changes the relative e-vector (``flight.blocks.e_cor``)."""

    PAIR = "pair"     # +S at u and -S at u + 180 deg: the optimum, no net Delta a
    PAPER = "paper"   # the paper's operations: t_e at the apse and two t_e/2 compensations


@dataclass(frozen=True, slots=True)
class GuidanceConfig:
    """Guidance settings (units in the names; km and days as in the scenario file)."""

    raan_phase_days: float = 30.0       # planned duration of the RAAN phase (coast at the hold level)
    max_hold_offset_km: float = 20.0    # |Delta a hold| limit
    approach_reserve_km: float = 25.0   # along-track offset the RAAN phase aims at (behind/ahead)
    approach_days: float = 2.0          # horizon of u_cor when the offset must still be closed
    centring_days: float = 1.0          # horizon for centring the ellipse in the setup phase
    setup_lead_days: float = 1.5        # expected time from RAAN end to circumnavigation (e-vector aim)
    setup_days: float = 1.0             # expected ellipse-setup duration: the e-vector aim is for its end
    #: after this long in the setup, hand over to keeping once the e- and i-vectors hold, the
    #: centre and Delta a left to keeping (differential drag can undo every Delta a trim the
    #: setup makes); only with keeping enabled; 0: never
    setup_handover_days: float = 5.0
    e_cor_mode: ECorMode = ECorMode.PAIR
    double_duty: bool = True            # place along-track firings to build the e-vector (False: as the paper)
    fix_raan_in_i_cor: bool = True      # i_cor also nulls the residual Delta Omega (i-vector aim)
    min_burn_s: int = 2                 # shorter corrections are not worth a firing
    da_tol_m: float = 6.0               # Delta a tolerance at the end of approach / setup
    i_tol_deg: float = 0.0015           # |i-vector error| tolerance
    e_tol: float = 4.0e-5               # |e-vector error| tolerance
    centre_tol_km: float = 1.5          # ellipse centre along-track tolerance
    planning_lead_s: float = 300.0      # plan a firing this long before it may start
    #: Telemetry cadence; also when the controller is stepped between its own wake-ups, so the
    #: guidance is asked for its next firing (and stale inputs noticed) at least this often. Each
    #: is a lockstep grant: 3,466 of the default run's 7,807 (README, Speed).
    telemetry_interval_s: float = 1800.0

    @classmethod
    def from_section(cls, section: Mapping[str, Any] | None) -> "GuidanceConfig":
        """Settings from the scenario's validated ``flight.guidance`` section
        (``interfaces.scenario_config.GuidanceSection``: its mapping view holds the keys given;
        None or keys left out: the defaults here). No checks: the scenario loader is the one
        validator."""
        kw = dict(section or {})
        if "e_cor_mode" in kw:
            kw["e_cor_mode"] = ECorMode(kw["e_cor_mode"])
        return cls(**kw)

    @property
    def raan_phase_s(self) -> float:
        return self.raan_phase_days * DAY_S

    @property
    def max_hold_offset_m(self) -> float:
        return self.max_hold_offset_km * 1e3

    @property
    def approach_reserve_m(self) -> float:
        return self.approach_reserve_km * 1e3

    @property
    def approach_s(self) -> float:
        return self.approach_days * DAY_S

    @property
    def centring_s(self) -> float:
        return self.centring_days * DAY_S

    @property
    def setup_lead_s(self) -> float:
        return self.setup_lead_days * DAY_S

    @property
    def setup_lead_ns(self) -> int:
        return int(self.setup_lead_days * DAY_NS)

    @property
    def setup_ns(self) -> int:
        return int(self.setup_days * DAY_NS)

    @property
    def setup_handover_ns(self) -> int:
        return int(self.setup_handover_days * DAY_NS)

    @property
    def i_tol_rad(self) -> float:
        return math.radians(self.i_tol_deg)

    @property
    def centre_tol_m(self) -> float:
        return self.centre_tol_km * 1e3

    @property
    def planning_lead_ns(self) -> int:
        return int(self.planning_lead_s * NS_PER_S)

    @property
    def telemetry_interval_ns(self) -> int:
        return int(self.telemetry_interval_s * NS_PER_S)


class ResetVector(enum.Enum):
    """Which relative vector the keeping guidance turns when the e/i angle leaves the deadband."""

    I = "i"   # cross-track firings: v |di| per radian (2.65 m/s here), the default
    E = "e"   # along-track pairs: (v/2) |de| per radian (3.79 m/s here)


@dataclass(frozen=True, slots=True)
class KeepingConfig:
    """Ellipse keeping and collision-risk guard settings (scenario ``flight.keeping``).

    Absent, null or ``enabled: false``: no firing in circumnavigation (the paper's plan).
    """

    enabled: bool = False
    min_rw_separation_km: float = 1.5     # e/i deadband: the mean radial-cross-track separation floor
    deadband_margin_deg: float = 5.0      # start the i-vector reset this far inside the deadband
    centre_tol_km: float = 1.0            # along-track centre of the ellipse kept within this
    da_tol_m: float = 2.0                 # Delta a trim tolerance (10 m of error drift 1.4 km/day)
    guard_min_range_km: float = 0.5       # collision-risk guard: predicted range threshold
    guard_horizon_days: float = 1.0       # ... over this horizon
    avoid_drift_km_per_day: float = 2.0   # avoidance: along-track drift away from the target
    reset_vector: ResetVector = ResetVector.I

    @classmethod
    def from_section(cls, section: Mapping[str, Any] | None) -> "KeepingConfig":
        """Settings from the validated ``flight.keeping`` section (None: disabled; keys left
        out: the defaults here). No checks: the scenario loader is the one validator."""
        kw = dict(section or {})
        if "reset_vector" in kw:
            kw["reset_vector"] = ResetVector(kw["reset_vector"])
        return cls(**kw)

    @property
    def min_rw_separation_m(self) -> float:
        return self.min_rw_separation_km * 1e3

    @property
    def deadband_margin_rad(self) -> float:
        return math.radians(self.deadband_margin_deg)

    @property
    def centre_tol_m(self) -> float:
        return self.centre_tol_km * 1e3

    @property
    def guard_min_range_m(self) -> float:
        return self.guard_min_range_km * 1e3

    @property
    def guard_horizon_s(self) -> float:
        return self.guard_horizon_days * DAY_S

    @property
    def avoid_drift_m_s(self) -> float:
        return self.avoid_drift_km_per_day * 1e3 / DAY_S
