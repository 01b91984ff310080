# Fault profile (issue 11): the thruster is lost for good at day 40 (in the RAAN phase of
# ep_gemini). Firings are still accepted but produce nothing, and the thruster controller does
# not know it (reports: commanded: each 'stopped' event gives the commanded delta-v), so only the
# orbit can tell: the flight software compares the next clean uplinked mean elements with its
# prediction (flight.thruster_health) and finds no change. The ellipse is never set up.
# Measured 2026-12-15 with ellipse keeping (ep_gemini, seed 1, in-process): no ellipse (a
# documented safe stop); the reversed RAAN series (day 53.3) and the approach fire into nothing;
# the orbit check finds eta 0.0 +- 0.01 (burn_ineffective) and the thruster is suspect at day
# 53.96 (thruster_suspect, 6 firings after the loss); then 7 probe firings after back-offs of 1,
# 2, 4, 8, 8, 8, 8 d, all ineffective (thruster_probe_failed). 13 firings after the loss (was 355),
# 16 in all; truth delta-v 3.36 m/s, all before the loss (the summary's total_dv_mps, from the
# truth's firing records; the thruster's reports sum to 17.0 m/s, false after the loss); every rule kept.
# Run: epg run ep_gemini --faults thruster_loss
faults:
  - {kind: thruster_loss, start_days: 40.0, reports: commanded}
