"""INTERIM flight stand-in for backbone bring-up: only logs. Replaced by flight.controller."""
from __future__ import annotations

from interfaces.messages import FlightTelemetryMsg, GnssFixMsg, IlluminationMsg, ThrusterEventMsg, UplinkFrameMsg


class LoggingFlight:
    name = "flight"
    inputs = (GnssFixMsg, IlluminationMsg, UplinkFrameMsg, ThrusterEventMsg)
    outputs = (FlightTelemetryMsg,)

    def __init__(self, data, epoch_ns, rng):
        self.period_ns = 5_736 * 10**9

    def reset(self, t_ns):
        self.next_ns = t_ns
        self.n = 0

    def on_message(self, msg):
        self.n += 1

    def update(self, t_ns):
        if t_ns < self.next_ns:
            return []
        self.next_ns = t_ns + self.period_ns
        return [FlightTelemetryMsg(t_ns, "commissioning", 1.0, 0.0, 0.0, 0, 0, 0, 0, 0, 0, 0, False, 0.0)]

    def next_wakeup_ns(self):
        return self.next_ns
