"""Mission phases: an explicit state machine (AAS 23-296, "EP-Gemini Control Framework").

commissioning -> raan -> approach -> ellipse_setup -> circumnavigation, forward only.
Each transition happens for a stated reason, produces one PhaseChangeMsg, and is refused
(ValueError) if it is not an edge of the machine.
"""
from __future__ import annotations

import enum

from interfaces.messages import PhaseChangeMsg


class Phase(enum.Enum):
    COMMISSIONING = "commissioning"
    RAAN = "raan"
    APPROACH = "approach"
    ELLIPSE_SETUP = "ellipse_setup"
    CIRCUMNAVIGATION = "circumnavigation"


#: Allowed transitions.
EDGES = {
    Phase.COMMISSIONING: (Phase.RAAN,),
    Phase.RAAN: (Phase.APPROACH,),
    Phase.APPROACH: (Phase.ELLIPSE_SETUP,),
    Phase.ELLIPSE_SETUP: (Phase.CIRCUMNAVIGATION,),
    Phase.CIRCUMNAVIGATION: (),
}

#: Phases in which the thruster may fire (circumnavigation too when ellipse keeping is on).
FIRING_PHASES = frozenset({Phase.RAAN, Phase.APPROACH, Phase.ELLIPSE_SETUP})
KEEPING_FIRING_PHASES = FIRING_PHASES | {Phase.CIRCUMNAVIGATION}


class PhaseMachine:
    """Current phase, when it started, and the transition log."""

    def __init__(self, t_ns: int, phase: Phase = Phase.COMMISSIONING,
                 firing_phases: frozenset[Phase] = FIRING_PHASES) -> None:
        self.phase = phase
        self.firing_phases = firing_phases
        self.since_ns = t_ns
        self.history: list[tuple[int, Phase, str]] = [(t_ns, phase, "start")]

    def go(self, to: Phase, t_ns: int, reason: str) -> PhaseChangeMsg:
        if to not in EDGES[self.phase]:
            raise ValueError(f"phase transition {self.phase.value} -> {to.value} is not allowed")
        msg = PhaseChangeMsg(t_ns, self.phase.value, to.value, reason)
        self.phase = to
        self.since_ns = t_ns
        self.history.append((t_ns, to, reason))
        return msg

    @property
    def may_fire(self) -> bool:
        return self.phase in self.firing_phases


def commissioning_done(t_ns: int, separation_ns: int, commissioning_s: float, have_fresh_data: bool) -> str | None:
    """Reason to leave commissioning, or None."""
    if (t_ns - separation_ns) * 1e-9 >= commissioning_s and have_fresh_data:
        return f"commissioning over ({commissioning_s / 86400:.1f} d) and fresh uplinked elements"
    return None


def approach_done(along_track_m: float, da_err_m: float, distance_m: float, da_tol_m: float) -> str | None:
    """Reason to end the approach: along-track distance below the limit and Delta a at its goal."""
    if abs(along_track_m) < distance_m and abs(da_err_m) <= da_tol_m:
        return (f"along-track {along_track_m / 1e3:+.1f} km within {distance_m / 1e3:.0f} km, "
                f"Delta a error {da_err_m:+.1f} m")
    return None


def setup_handover(i_err_rad: float, e_err: float, along_track_m: float, da_err_m: float, i_tol_rad: float,
                   e_tol: float, days_in_setup: float) -> str | None:
    """Reason to end a long ellipse setup with the centre still off: the i- and e-vectors (the
    passive safety: radial and cross-track separation) within their tolerances; keeping then
    trims the centre and Delta a."""
    if abs(i_err_rad) <= i_tol_rad and abs(e_err) <= e_tol:
        return (f"ellipse established, centre left to keeping: after {days_in_setup:.1f} days of setup "
                f"|i-vector error| {i_err_rad * 57.29578:.5f} deg, |e-vector error| {e_err:.2e} hold; "
                f"centre {along_track_m / 1e3:+.2f} km, Delta a error {da_err_m:+.1f} m (keeping trims them)")
    return None


def setup_done(i_err_rad: float, e_err: float, along_track_m: float, da_err_m: float,
               i_tol_rad: float, e_tol: float, y_tol_m: float, da_tol_m: float) -> str | None:
    """Reason to end the ellipse setup: i-vector, e-vector, centring and Delta a all on target."""
    if abs(i_err_rad) <= i_tol_rad and abs(e_err) <= e_tol and abs(along_track_m) <= y_tol_m and abs(da_err_m) <= da_tol_m:
        return (f"ellipse established: |i-vector error| {i_err_rad * 57.29578:.5f} deg, |e-vector error| {e_err:.2e}, "
                f"centre {along_track_m / 1e3:+.2f} km, Delta a error {da_err_m:+.1f} m")
    return None
