# Fault profile (issue 11): an unreliable ground link: one contact in ten missed, and each
# uplink frame dropped (5 %), duplicated (5 %: the flight software's anti-replay window
# rejects the copy) or with one bit flipped (5 %: the HMAC check rejects it).
# Measured before ellipse keeping and the merges of 2026-12-15 (ep_gemini, seed 1; to re-measure): ellipse set up, RPO 24.6 d, 8.33 m/s; 66 frames rejected
# (replays, bad HMAC), none used; every rule kept.
# Run: epg run ep_gemini --faults link_errors
faults:
  - {kind: missed_contacts, probability: 0.1}
  - {kind: uplink_errors, drop_probability: 0.05, duplicate_probability: 0.05, bitflip_probability: 0.05}
