"""Ground-segment messages: contacts, downlinks, mean-element estimates, uplink frames."""
from __future__ import annotations

from interfaces.messages.base import field, message


@message("epg/ground/contact", version=1)
class ContactMsg:
    """A ground contact (downlink and uplink window)."""

    t_ns: int = field("contact start, UTC ns since 1970")
    end_ns: int = field("contact end, UTC ns since 1970")
    station: str = field("station name, or 'cadence'")
    spacecraft: str = field("target | chaser | both")


@message("epg/ground/downlink/{spacecraft}", version=1)
class DownlinkMsg:
    """Stored GNSS fixes received from a spacecraft during a contact."""

    t_ns: int = field("reception time, UTC ns since 1970")
    spacecraft: str = field("target | chaser")
    n_fixes: int = field("number of fixes received")
    first_fix_ns: int = field("time of the oldest fix received, UTC ns")
    last_fix_ns: int = field("time of the newest fix received, UTC ns")


@message("epg/ground/estimate/{spacecraft}", version=2)
class MeanElementsEstimateMsg:
    """Mean orbit elements estimated from one contact's fixes (theory named in `theory`)."""

    t_ns: int = field("time the estimate was made, UTC ns since 1970")
    spacecraft: str = field("target | chaser")
    theory: str = field("mean-element theory, e.g. eckstein-hechler-j6")
    epoch_ns: int = field("epoch of the elements, UTC ns since 1970")
    a_m: float = field("mean semi-major axis (m)")
    ex: float = field("mean e*cos(argp)")
    ey: float = field("mean e*sin(argp)")
    i_rad: float = field("mean inclination (rad)")
    raan_rad: float = field("mean RAAN (rad)")
    u_rad: float = field("mean argument of latitude (rad)")
    sigma: tuple = field("1-sigma of (a_m, ex, ey, i_rad, raan_rad, u_rad)")
    n_fixes: int = field("fixes used")
    residual_a_rms_m: float = field("post-fit RMS of the per-fix mean semi-major-axis residuals (m)")
    n_fixes_rejected: int = field("fixes of the arc rejected as outliers (robust residual gate; in n_fixes)", default=0)


@message("epg/ground/uplink", version=1)
class UplinkFrameMsg:
    """An authenticated telecommand frame to the chaser (hex of the frame bytes)."""

    t_ns: int = field("transmission time, UTC ns since 1970")
    frame_seq: int = field("frame sequence number (also inside the authenticated header)")
    frame_hex: str = field("header || payload || HMAC-SHA256, hex")
