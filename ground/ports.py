"""The ground segment's ports: what it takes from the bus and what it publishes.

Class attributes only, importable without the estimation (see ``sim/ports.py`` for why);
:class:`ground.component.GroundSegment` inherits them: one declaration.
"""
from interfaces.messages import ContactMsg, DownlinkMsg, EventMsg, GnssFixMsg, MeanElementsEstimateMsg, UplinkFrameMsg


class GroundPorts:
    name = "ground"
    inputs = (GnssFixMsg,)
    outputs = (ContactMsg, DownlinkMsg, MeanElementsEstimateMsg, UplinkFrameMsg, EventMsg)
    #: Granted only when due (``interfaces.component``): the fixes are stored until a contact,
    #: and ``update`` acts only at the times ``next_wakeup_ns`` names (a contact, an uplink).
    wakes_on = ()
