# Fault profile (issue 11): GNSS outages of both receivers, 90 min long, one a day on
# average (a Poisson schedule drawn from the run seed), plus a 1-day outage of the
# chaser's receiver from day 55.5 (the ellipse setup of ep_gemini, seed 1). Contacts after
# an outage have fewer fixes (fewer than 10: no estimate, no uplink); without a fix for
# two orbits the flight software stops firing (firing_inhibited_no_gnss) and resumes with
# the next fix (gnss_resumed).
# Measured 2026-12-15 with ellipse keeping (ep_gemini, seed 1, in-process, 101 d): ellipse set
# up, RPO 24.6 d, 8.33 m/s to the ellipse (RAAN 5.28, setup 3.05) + 15.92 m/s of keeping
# (24.25 m/s), 46 firings; firing_inhibited_no_gnss at day 55.59 -> gnss_resumed 56.50,
# firing_inhibited_stale_data 56.02 -> firing_resumed 56.53; 92 outages drawn, 7 contacts with
# too few fixes (no estimate, uplink skipped); no commanded firing had to be withdrawn; min
# sqrt(R^2+W^2) over the circumnavigation 1.60 km; every rule kept (<= 900 s, gap >= 5841 s,
# SoC >= 0.80).
# Run: epg run ep_gemini --faults gnss_outages
faults:
  - {kind: gnss_random_outages, spacecraft: both, per_day: 1.0, duration_min: 90.0}
  - {kind: gnss_outage, spacecraft: chaser, start_days: 55.5, end_days: 56.5}
