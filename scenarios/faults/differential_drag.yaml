# Fault profile (issue 11): the chaser flies with 1.5x the target's drag area (0.045 m^2
# instead of 0.03: an attitude difference the flight software does not model), the case
# of issue 11: without ellipse keeping the ellipse is set up but drifts along-track afterwards
# (~70 km by day 60); ep_gemini's keeping now holds it, at a cost in delta-v.
# Measured 2026-12-15 (ep_gemini, seed 1, in-process, keeping on): ellipse set up, RPO 21.9 d,
# 8.37 m/s to set it up (raan 5.15, setup 3.22) + 16.23 m/s of keeping over the 49 days to day
# 101 (nominal 12.47 over 44; 24.6 m/s in all, 96 firings); ellipse 13.8 x 28.7 x 4.8 km (first
# 3 d); along-track centre held: 1.4 km on day 60, 1.9 km on day 101 (daily mean); dense min
# sqrt(R^2+W^2) 17 m at day 51.00 (end of the approach), 1.61 km in circumnavigation; min SoC
# 0.81; every rule kept.
# Run: epg run ep_gemini --faults differential_drag
faults:
  - {kind: drag_area, spacecraft: chaser, drag_area_m2: 0.045}
