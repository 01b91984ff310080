# Fault profile (issue 11): GNSS outliers on both receivers: one fix in a hundred is off by
# 0.5 to 2 km in a random direction (two faults: 500 m and 2 km, each p = 0.005). The
# ground's estimation rejects them by its robust residual gate (event
# gnss_outliers_rejected, n_fixes_rejected in each estimate): the uplinked elements are the
# fit of the clean fixes. On board, a 2 km fix shifts the firing timing by < 0.3 s (far
# inside the fix gate's 30 km, which is for impossible fixes).
# Measured 2026-12-15 with ellipse keeping (ep_gemini, seed 1, in-process, 101 d): the nominal
# outcome: ellipse set up, RPO 27.0 d, 8.99 m/s to the ellipse + 12.47 m/s of keeping
# (21.47 m/s), 52 firings, 13.82 x 28.29 x 4.82 km, min sqrt(R^2+W^2) over the
# circumnavigation 1.61 km; the ground rejected 2,876 fixes (1,353 gnss_outliers_rejected
# events; checked against the injected ones on a third of the arcs: 962 of 962, no good fix);
# no fix rejected on board; every rule kept (<= 900 s, gap >= 5883 s, SoC >= 0.81).
# Run: epg run ep_gemini --faults gnss_outliers
faults:
  - {kind: gnss_outliers, spacecraft: both, probability: 0.005, error_m: 500.0}
  - {kind: gnss_outliers, spacecraft: both, probability: 0.005, error_m: 2000.0}
