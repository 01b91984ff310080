# Fault profile (issue 11): GNSS outliers on both receivers: one fix in a hundred is off by
# 0.5 to 2 km in a random direction (two faults: 500 m and 2 km, each p = 0.005). The
# ground's estimation rejects them by its robust residual gate (event
# gnss_outliers_rejected, n_fixes_rejected in each estimate): the uplinked elements are the
# fit of the clean fixes. On board, a 2 km fix shifts the firing timing by < 0.3 s (far
# inside the fix gate's 30 km, which is for impossible fixes).
# Measured (ep_gemini, seed 1; to re-measure):
# Run: epg run ep_gemini --faults gnss_outliers
faults:
  - {kind: gnss_outliers, spacecraft: both, probability: 0.005, error_m: 500.0}
  - {kind: gnss_outliers, spacecraft: both, probability: 0.005, error_m: 2000.0}
