# Fault profile (issue 11): the resistojet delivers 70 % of the commanded thrust from day 35
# (in the RAAN phase of ep_gemini: a heater or feed-pressure degradation). The flight
# software plans with the nominal 6 mN; it learns the real acceleration from the thruster's
# delta-v report of each firing and from the uplinked mean elements.
# Expected (ep_gemini): the ellipse is still set up, with more, longer firings.
# Measured 2026-12-15 with ellipse keeping (ep_gemini, seed 1, in-process): ellipse set up, RPO
# 25.75 d, 8.09 m/s to the ellipse (RAAN 5.27, setup 2.82), 18 RPO firings, keeping 15.26 m/s
# (46 firings); every firing from day 35 is reported at 70 % (61 burn_short warnings, booked as
# delivered), the orbit check finds eta 1.00 of the booked change for the 28 firings large
# enough to judge, the thruster is never suspect; min sqrt(R^2 + W^2) over the circumnavigation
# 1.60 km (nominal 1.61); every rule kept (longest 900 s, shortest gap
# 5842 s, min SoC 0.80). Nominal: RPO 27.0 d, 8.99 m/s, 13 firings.
# Run: epg run ep_gemini --faults thruster_degraded
faults:
  - {kind: degraded, start_days: 35.0, level_fraction: 0.7}
