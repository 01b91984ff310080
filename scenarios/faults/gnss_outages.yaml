# Fault profile (issue 11): GNSS outages of both receivers, 90 min long, one a day on
# average (a Poisson schedule drawn from the run seed), plus a 1-day outage of the
# chaser's receiver from day 55.5 (the ellipse setup of ep_gemini, seed 1). Contacts after
# an outage have fewer fixes (fewer than 10: no estimate, no uplink); without a fix for
# two orbits the flight software stops firing (firing_inhibited_no_gnss) and resumes with
# the next fix (gnss_resumed).
# Measured before ellipse keeping and the merges of 2026-12-15 (ep_gemini, seed 1; to re-measure): ellipse set up, RPO 24.6 d, 8.33 m/s; every rule kept.
# Run: epg run ep_gemini --faults gnss_outages
faults:
  - {kind: gnss_random_outages, spacecraft: both, per_day: 1.0, duration_min: 90.0}
  - {kind: gnss_outage, spacecraft: chaser, start_days: 55.5, end_days: 56.5}
