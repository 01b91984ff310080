# Fault profile (issue 11): one firing in five is accepted by the thruster but not
# executed (valve or heater fault: started/stopped events with zero delta-v), and one in
# five of the others stops after half its commanded time. Which firings: counter draws of
# (run seed, burn id), so a re-flown run misfires the same ones.
# The thruster sees its misfires (reports: actual, the default): zero delta-v reported, so the
# flight software books them as no firing (event burn_no_effect) and re-plans; the orbit-based
# check is shown by thruster_loss.yaml (reports: commanded).
# Measured 2026-12-15 with ellipse keeping (ep_gemini, seed 1, in-process): ellipse set up, RPO
# 25.7 d, 8.40 m/s to the ellipse (RAAN 5.29, setup 3.11; 13 RPO firings, 3 of them misfired),
# keeping 13.09 m/s (41 firings). Burns 3-5 of the RAAN series misfire in a row: the series
# keeps firing to its hold level, and the thruster is suspect for one day (thruster_suspect,
# probe burn 6 effective by the orbit check: thruster_recovered); a second suspect day from
# day 89.3 (three misfired keeping firings). 12 misfires (burn_no_effect), 9 firings cut short
# (burn_short, booked as delivered); the orbit check finds eta 0.96-1.04 for the 20 firings
# large enough to judge. Keeping holds the ellipse: min sqrt(R^2 + W^2) over the circumnavigation
# 1.60 km (nominal 1.61). Every rule kept (longest 900 s, shortest gap 9112 s, min SoC 0.81).
# Before (2026-12-15 morning: the flight software booked a misfire as a full firing): no ellipse,
# the RAAN phase still coasting at day 101.
# Run: epg run ep_gemini --faults misfires
faults:
  - {kind: misfire, probability: 0.2}
  - {kind: cut_short, probability: 0.2, fraction: 0.5}
