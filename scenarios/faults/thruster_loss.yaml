# Fault profile (issue 11): the thruster is lost for good at day 40 (in the RAAN phase of
# ep_gemini). Firings are still accepted but produce nothing: the ellipse is never set up.
# Expected: no rule broken, no firing on stale or rejected data; the flight software does
# not yet notice (see the campaign report to the lead).
# Measured before ellipse keeping and the merges of 2026-12-15 (ep_gemini, seed 1; to re-measure): no ellipse; from day 53 the flight software commands 355
# firings that produce nothing (358 in all, 3.36 m/s before the loss), every rule kept.
# Run: epg run ep_gemini --faults thruster_loss
faults:
  - {kind: thruster_loss, start_days: 40.0, reports: commanded}
