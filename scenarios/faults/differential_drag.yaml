# Fault profile (issue 11): the chaser flies with 1.5x the target's drag area (0.045 m^2
# instead of 0.03: an attitude difference the flight software does not model), the case
# of issue 11: the ellipse is set up but drifts along-track afterwards (measured without ellipse keeping,
# which ep_gemini now has: ~70 km by day 60).
# Measured before ellipse keeping and the merges of 2026-12-15 (ep_gemini, seed 1; to re-measure): ellipse set up, RPO 21.9 d, 8.37 m/s (then drifts: issue 11).
# Run: epg run ep_gemini --faults differential_drag
faults:
  - {kind: drag_area, spacecraft: chaser, drag_area_m2: 0.045}
