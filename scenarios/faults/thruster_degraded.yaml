# Fault profile (issue 11): the resistojet delivers 70 % of the commanded thrust from day 35
# (in the RAAN phase of ep_gemini: a heater or feed-pressure degradation). The flight
# software plans with the nominal 6 mN; it learns the real acceleration from the thruster's
# delta-v report of each firing and from the uplinked mean elements.
# Expected (ep_gemini): the ellipse is still set up, with more, longer firings.
# Measured before ellipse keeping and the merges of 2026-12-15 (ep_gemini, seed 1; to re-measure), in-process): ellipse set up, RPO 25.8 d, 8.09 m/s, 18 firings
# (nominal: 27.0 d, 8.99 m/s, 13 firings); every rule kept.
# Run: epg run ep_gemini --faults thruster_degraded
faults:
  - {kind: degraded, start_days: 35.0, level_fraction: 0.7}
