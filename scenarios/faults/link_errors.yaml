# Fault profile (issue 11): an unreliable ground link: one contact in ten missed, and each
# uplink frame dropped (5 %), duplicated (5 %: the flight software's anti-replay window
# rejects the copy) or with one bit flipped (5 %: the HMAC check rejects it).
# Measured 2026-12-15 with ellipse keeping (ep_gemini, seed 1, in-process, 101 d): ellipse set
# up, RPO 24.6 d, 8.33 m/s to the ellipse (RAAN 5.28, setup 3.05) + 15.86 m/s of keeping
# (24.2 m/s), 48 firings; 66 frames rejected (36 replays, 28 bad HMAC, 1 bad length, 1 unknown
# key), none used; elements stale three times (days 42.42, 65.99, 86.07), each resumed within
# 0.13 d, no commanded firing withdrawn; min sqrt(R^2+W^2) over the circumnavigation 1.60 km;
# every rule kept (<= 900 s, gap >= 5831 s, SoC >= 0.80).
# Run: epg run ep_gemini --faults link_errors
faults:
  - {kind: missed_contacts, probability: 0.1}
  - {kind: uplink_errors, drop_probability: 0.05, duplicate_probability: 0.05, bitflip_probability: 0.05}
