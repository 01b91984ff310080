# Measured position differences (m), tests/physics/test_truth_vs_satkit.py on this machine
# (2026-12-15, satkit 0.24.1, numpy 2.4, scipy 1.17, pyerfa 2.0.1.5). The test asserts each
# figure within a factor MARGIN (3) either way: a larger one is a regression, a much smaller
# one means the figure here is stale (update it, with the reason, in README.md).
full_vs_satkit_same_eop:      # our propagator given satkit's finals2000A.all
  day_1_m: 0.021
  day_7_m: 4.008
full_vs_satkit_ut1_utc:       # our default: UT1 = UTC, no polar motion
  day_1_m: 0.815
  day_7_m: 10.133
halving_tolerance_day_7_m: 0.0159   # ours vs ours with rtol and atol halved (numerical error)
