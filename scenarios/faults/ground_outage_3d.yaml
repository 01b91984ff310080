# Fault profile (issue 11): the ground segment is down for 3 days from day 55.5 (the
# ellipse setup of ep_gemini, seed 1, starts at day 55.4): no contact, no downlink, no
# uplink. The onboard elements go stale after flight.stale_data_limit_min (700 min): the
# flight software stops firing (event firing_inhibited_stale_data) and resumes after the
# first fresh uplink (firing_resumed). The fixes stored on board are downlinked at the
# first contact after.
# Measured 2026-12-15 with ellipse keeping (ep_gemini, seed 1, in-process, 101 d): the
# elements go stale at day 55.89, 12 min before the commanded second half of an e_cor pair
# (+S 290 s): it is withdrawn (burn_cancelled_stale_data, the thruster's 'cancelled') and the
# e_cor round dropped (e_cor_replanned); firing_resumed at 58.58, a new pair from fresh data;
# the Delta a hold of the interrupted pair drifted the centre for 2.7 d, and re-centring with
# <= 300 m of Delta a puts the ellipse at day 66.56: RPO 36.6 d, 10.89 m/s to the ellipse
# (setup 5.51) + 13.11 m/s of keeping (24.0 m/s), 36 firings; min sqrt(R^2+W^2) over the
# circumnavigation 0.58 km; every rule kept (<= 900 s, gap >= 6033 s, SoC >= 0.80). (Before
# the withdrawal the firing flew 7 min after the elements went stale: RPO 30.3 d, 25.3 m/s.)
# Run: epg run ep_gemini --faults ground_outage_3d
faults:
  - {kind: ground_outage, start_days: 55.5, duration_days: 3.0}
