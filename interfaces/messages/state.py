"""Truth-side outputs of the simulator: GNSS fixes, truth states, illumination, thruster events, truth firings."""
from __future__ import annotations

from interfaces.messages.base import Vec3, field, message


@message("epg/sim/gnss/{spacecraft}", version=1)
class GnssFixMsg:
    """One GNSS navigation fix of a spacecraft (onboard receiver output), GCRF."""

    t_ns: int = field("fix time, UTC ns since 1970")
    spacecraft: str = field("target | chaser")
    r_gcrf_m: Vec3 = field("measured position, GCRF (m)")
    v_gcrf_m_s: Vec3 = field("measured velocity, GCRF (m/s)")
    sigma_pos_m: float = field("1-sigma position noise per axis (m)")
    sigma_vel_m_s: float = field("1-sigma velocity noise per axis (m/s)")


@message("epg/sim/truth/{spacecraft}", version=1)
class TruthStateMsg:
    """Truth state of a spacecraft for the log (never an input to flight or ground)."""

    t_ns: int = field("state time, UTC ns since 1970")
    spacecraft: str = field("target | chaser")
    r_gcrf_m: Vec3 = field("position, GCRF (m)")
    v_gcrf_m_s: Vec3 = field("velocity, GCRF (m/s)")
    mass_kg: float = field("mass (kg)")


@message("epg/sim/relative", version=1)
class RelativeStateMsg:
    """Truth position of the chaser relative to the target, in the target's RSW frame."""

    t_ns: int = field("state time, UTC ns since 1970")
    r_chaser_target_rsw_m: Vec3 = field("chaser minus target position in the target RSW frame (m)")
    v_chaser_target_rsw_m_s: Vec3 = field("relative velocity seen in the rotating target RSW frame (m/s)")
    range_m: float = field("distance chaser-target (m)")


@message("epg/sim/illumination", version=1)
class IlluminationMsg:
    """Chaser illumination for the battery model."""

    t_ns: int = field("time, UTC ns since 1970")
    sunlit_fraction: float = field("fraction of the solar disc visible: 1 sunlit, 0 umbra")
    sun_gcrf_unit: Vec3 = field("unit vector chaser->Sun, GCRF")
    sun_rsw_unit: Vec3 = field("unit vector chaser->Sun in the chaser's RSW frame")


@message("epg/sim/thruster", version=1)
class ThrusterEventMsg:
    """What the simulated thruster did with a command: accepted, started, stopped, refused, cancelled."""

    t_ns: int = field("event time, UTC ns since 1970")
    burn_id: int = field("burn id of the command")
    kind: str = field("accepted | started | stopped | refused | cancelled")
    reason: str = field("why (for refused), else empty")
    dv_m_s: float = field("delta-v delivered by this burn so far (m/s)")
    propellant_kg: float = field("propellant left (kg)")
    mass_kg: float = field("chaser mass (kg)")


@message("epg/sim/firing", version=1)
class TruthFiringMsg:
    """Truth record of one executed firing, stamped at its stop (never an input to flight or ground).

    What the truth integration really flew, whatever the thruster reports in its
    :class:`ThrusterEventMsg` (a ``reports: commanded`` fault makes the 'stopped' event carry
    the commanded delta-v): the post-run analysis books delta-v from this record. Exactly one
    per firing that started (also a firing with zero thrust: misfire, stuck off, lost), in
    the truth's time order. Not on ``epg/sim/truth/...``: that template's placeholder would
    match ``firing`` as a spacecraft name.
    """

    t_ns: int = field("stop time of the firing, UTC ns since 1970 (= stop_ns)")
    burn_id: int = field("burn id of the command")
    start_ns: int = field("true start of thrust, UTC ns since 1970")
    stop_ns: int = field("true end of thrust, UTC ns since 1970 (a cut-short firing stops early)")
    thrust_n: float = field("true thrust level flown (N); 0 for a misfire or a thruster off")
    isp_s: float = field("true specific impulse (s)")
    thrust_rsw_unit: Vec3 = field("true thrust unit vector in the chaser's RSW frame (pointing error included)")
    dv_m_s: float = field("true delta-v delivered, Isp g0 ln(m_start / m_stop) (m/s)")
    mass_start_kg: float = field("true chaser mass at the start (kg)")
    mass_kg: float = field("true chaser mass after the firing (kg)")
