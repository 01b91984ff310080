"""Flight-software outputs: telecommand responses, telemetry, phase changes."""
from __future__ import annotations

from interfaces.messages.base import field, message


@message("epg/flight/tc_response", version=1)
class TelecommandResponseMsg:
    """Exactly one response per received telecommand frame."""

    t_ns: int = field("time of the response, UTC ns since 1970")
    frame_seq: int = field("sequence number claimed by the frame (-1 if unreadable)")
    accepted: bool = field("true if accepted")
    reason: str = field("ok, or the rejection reason")
    frame_sha256: str = field("SHA-256 of the frame bytes, hex (binds the verdict to the frame)")


@message("epg/flight/telemetry", version=3)
class FlightTelemetryMsg:
    """Housekeeping and guidance telemetry of the chaser."""

    t_ns: int = field("time, UTC ns since 1970")
    phase: str = field("commissioning | raan | approach | ellipse_setup | circumnavigation")
    soc: float = field("battery state of charge, 0..1")
    dv_used_m_s: float = field("cumulative commanded delta-v (m/s)")
    propellant_kg: float = field("propellant left, onboard estimate (kg)")
    delta_a_m: float = field("mean a chaser - target (m), NaN-free: 0 before the first uplink")
    delta_e: float = field("mean |e| chaser - target")
    delta_ex: float = field("mean ex chaser - target")
    delta_ey: float = field("mean ey chaser - target")
    delta_i_rad: float = field("mean i chaser - target (rad)")
    delta_raan_rad: float = field("mean RAAN chaser - target (rad)")
    delta_u_rad: float = field("mean u chaser - target (rad)")
    have_uplink: bool = field("an accepted uplink has been received")
    data_age_s: float = field("age of the newest uplinked elements (s)")
    along_track_m: float = field("mean along-track offset a (du + cos i dRAAN), chaser - target (m)", default=0.0)
    n_tc_rejected: int = field("telecommand frames rejected so far", default=0)
    n_burns: int = field("firings executed so far", default=0)
    n_burns_refused: int = field("firing requests refused by the scheduler so far", default=0)
    firing_inhibited: bool = field("firing stopped: uplinked elements missing or stale", default=False)
    da_err_m: float = field("Delta a minus its goal (desired + drift-free offset) (m)", default=0.0)
    i_vec_err_rad: float = field("|desired - current relative i-vector (Delta i, sin i dRAAN)| (rad)", default=0.0)
    e_vec_err_m: float = field("a |desired - current relative e-vector| (aimed at the setup end): radial amplitude error (m)", default=0.0)
    thruster_suspect: bool = field("thruster suspect after ineffective firings: no firing but probes", default=False)
    n_burns_ineffective: int = field("firings judged ineffective so far (thruster report or orbit)", default=0)
    n_gnss_rejected: int = field("own GNSS fixes rejected by the onboard fix gate so far", default=0)


@message("epg/flight/phase", version=1)
class PhaseChangeMsg:
    """A mission-phase transition."""

    t_ns: int = field("time, UTC ns since 1970")
    from_phase: str = field("previous phase")
    to_phase: str = field("new phase")
    reason: str = field("why")


@message("epg/flight/burn_plan", version=1)
class BurnPlanMsg:
    """A maneuver block's plan (one message per planned firing series)."""

    t_ns: int = field("time planned, UTC ns since 1970")
    block: str = field("raan_cor | u_cor | i_cor | e_cor")
    n_burns: int = field("number of firings planned")
    total_dv_m_s: float = field("planned delta-v (m/s)")
    first_start_ns: int = field("first firing start, UTC ns")
    detail: str = field("human-readable plan")
