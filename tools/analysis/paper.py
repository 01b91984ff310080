"""The paper's results (AAS 23-296, Lin, Kong, Semeraro, McMahon): the one home of the figures
every run is compared with (``epg run``'s headline, the report's table and plots).

RPO duration 41 days from the start of the RAAN phase to the safety ellipse, 29.4 m/s of
delta-v for it out of the 67.5 m/s the 270 N s of total impulse give the 4 kg chaser, and a
safety ellipse of 14 x 27 x 8 km (radial x along-track x cross-track, peak to peak). The ideal
size for the desired relative elements (de = 0.001, di = 0.02 deg at a = 6925 km) is
2a de x 4a de x 2a di = 13.9 x 27.7 x 4.8 km.
"""
from __future__ import annotations

RPO_DAYS = 41.0
DV_M_S = 29.4
DV_CAPACITY_M_S = 67.5
ELLIPSE_KM = (14.0, 27.0, 8.0)          # R, S, W peak to peak
IDEAL_ELLIPSE_KM = (13.9, 27.7, 4.8)    # 2a de x 4a de x 2a di for the desired elements


def ellipse_text(km=ELLIPSE_KM) -> str:
    """``"14 × 27 × 8"`` (no unit)."""
    return " × ".join(f"{x:g}" for x in km)
