# Fault profile (issue 11): the ground segment is down for 3 days from day 55.5 (the
# ellipse setup of ep_gemini, seed 1, starts at day 55.4): no contact, no downlink, no
# uplink. The onboard elements go stale after flight.stale_data_limit_min (700 min): the
# flight software stops firing (event firing_inhibited_stale_data) and resumes after the
# first fresh uplink (firing_resumed). The fixes stored on board are downlinked at the
# first contact after.
# Measured before ellipse keeping and the merges of 2026-12-15 (ep_gemini, seed 1; to re-measure): firing stopped at day 55.9 (stale), resumed at 58.6, ellipse
# set up at day 60.3: RPO 30.3 d, 9.49 m/s (nominal 27.0 d, 8.99 m/s); every rule kept.
# Run: epg run ep_gemini --faults ground_outage_3d
faults:
  - {kind: ground_outage, start_days: 55.5, duration_days: 3.0}
