"""The truth simulator's ports: what it takes from the bus and what it publishes.

Class attributes only, importable without the physics (numba, the atmosphere): the access
control and the bundle routing of every process (``tools.runtime.credentials``) read them,
and a flight process would otherwise import the whole simulator at its first publication
(0.25-0.4 s on the grant chain). :class:`sim.truth.TruthSimulator` inherits them: one
declaration.
"""
from interfaces.messages import (EventMsg, GnssFixMsg, IlluminationMsg, RelativeStateMsg, ThrustCancelMsg,
                                 ThrustCommandMsg, ThrusterEventMsg, TruthFiringMsg, TruthStateMsg)


class TruthPorts:
    name = "sim"
    inputs = (ThrustCommandMsg, ThrustCancelMsg)
    outputs = (GnssFixMsg, TruthStateMsg, RelativeStateMsg, IlluminationMsg, ThrusterEventMsg, TruthFiringMsg,
               EventMsg)
