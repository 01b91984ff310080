# Fault profile (issue 11): attitude-dependent drag area of the chaser. Between firings it
# sun-points to charge (ep_gemini's body-fixed wings): the relative wind sweeps over the 3U
# body once per orbit, on average its mean projected area over all attitudes, surface / 4 =
# (4 x 0.10 x 0.34 + 2 x 0.10 x 0.10) / 4 = 0.039 m^2 (Cauchy's theorem for a convex body;
# between the side face 0.034 and the 45-deg diagonal 0.042). While firing it thrust-points:
# most firings are along-track (+-S), the nozzle's 10 x 10 cm end face in the flow: 0.01 m^2.
# The target keeps its nominal 0.03 m^2 and the flight software models 0.03 m^2 for both: a
# differential drag of ~1.3x between firings (cf. differential_drag, 1.5x all the time).
# Measured 2026-12-15 (ep_gemini, seed 1, in-process, keeping on): ellipse set up, RPO 24.7 d
# (nominal 27.0), 8.61 m/s to set it up (raan 5.21, setup 3.39) + 16.15 m/s of keeping over the
# 46 days to day 101 (nominal 12.47 over 44; 24.8 m/s in all, 90 firings); ellipse 13.8 x 29.0
# x 4.9 km (first 3 d); along-track centre held: 0.3 km on day 60, 1.4 km on day 101 (daily
# mean); dense min sqrt(R^2+W^2) 19 m at day 51.86 (end of the approach), 1.60 km in
# circumnavigation; min SoC 0.80; every rule kept.
# Run: epg run ep_gemini --faults attitude_drag
faults:
  - {kind: attitude_drag, spacecraft: chaser, charging_drag_area_m2: 0.039, firing_drag_area_m2: 0.01}
