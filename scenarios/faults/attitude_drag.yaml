# Fault profile (issue 11): attitude-dependent drag area of the chaser. Between firings it
# sun-points to charge (ep_gemini's body-fixed wings): the relative wind sweeps over the 3U
# body once per orbit, on average its mean projected area over all attitudes, surface / 4 =
# (4 x 0.10 x 0.34 + 2 x 0.10 x 0.10) / 4 = 0.039 m^2 (Cauchy's theorem for a convex body;
# between the side face 0.034 and the 45-deg diagonal 0.042). While firing it thrust-points:
# most firings are along-track (+-S), the nozzle's 10 x 10 cm end face in the flow: 0.01 m^2.
# The target keeps its nominal 0.03 m^2 and the flight software models 0.03 m^2 for both: a
# differential drag of ~1.3x between firings (cf. differential_drag, 1.5x all the time).
# Measured (ep_gemini, seed 1, in-process, 2026-12-15): to re-measure.
# Run: epg run ep_gemini --faults attitude_drag
faults:
  - {kind: attitude_drag, spacecraft: chaser, charging_drag_area_m2: 0.039, firing_drag_area_m2: 0.01}
