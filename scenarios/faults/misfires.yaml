# Fault profile (issue 11): one firing in five is accepted by the thruster but not
# executed (valve or heater fault: started/stopped events with zero delta-v), and one in
# five of the others stops after half its commanded time. Which firings: counter draws of
# (run seed, burn id), so a re-flown run misfires the same ones.
# Measured before ellipse keeping and the merges of 2026-12-15 (ep_gemini, seed 1; to re-measure): NO ELLIPSE. Burn 1 of the RAAN series is cut short and burn 3
# misfires; the flight software books the misfire as a full firing (zero delta-v reported:
# it falls back to the nominal acceleration), never tops up the hold level (-1.03 km
# instead of -3.47 km), so the along-track offset closes 3x slower and the RAAN phase is
# still coasting at day 101 (2.03 m/s). Every rule kept. A flight reaction is missing.
# Run: epg run ep_gemini --faults misfires
faults:
  - {kind: misfire, probability: 0.2}
  - {kind: cut_short, probability: 0.2, fraction: 0.5}
