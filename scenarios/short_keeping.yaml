# Short CI mission for ellipse keeping (issue 10): short_setup (co-located separation, 0.3-day
# commissioning, ellipse set up in ~2.3 d), but the e-vector is set up 42 deg ahead of the
# i-vector, near the edge of the keeping deadband (about 45 deg for a 1.5 km radial-cross-track
# floor), so within a day of circumnavigation the keeping guidance turns the i-vector to the
# other edge of the deadband and the separation grows again instead of falling to 0 as J2
# turns the e-vector on (8.8 deg/day). Gravity 8x8 as short_setup.
base: short_setup

scenario:
  name: short_keeping
  duration_days: 4.5

flight:
  desired:
    e_direction_deg: 42.0       # near the keeping deadband from the start (see the top of this file)
  keeping:                      # as ep_gemini (short_setup turns it off)
    enabled: true
    min_rw_separation_km: 1.5
    deadband_margin_deg: 5.0
    centre_tol_km: 1.0
    da_tol_m: 4.0
    guard_min_range_km: 0.5
    guard_horizon_days: 1.0
    avoid_drift_km_per_day: 2.0
