# EP-Gemini default scenario: AAS 23-296 (Lin, Kong, Semeraro, McMahon), with the paper's
# slips corrected as DEVELOPERS.md says (6 mN, not 6 uN; e = 0.0019, not 0.0019 deg;
# total impulse 270 N*s, not "total specific impulse 270 s").
# Units: km, deg, days, minutes only where the key says so; everything else SI.
scenario:
  name: ep_gemini
  epoch_utc: "2024-06-01T00:00:00Z"
  duration_days: 101.0          # separation + 30 d commissioning + RPO (~41 d) + 30 d circumnavigation
  seed: 1

target:
  # Paper, "Numerical Simulation": osculating elements at separation (t = 0).
  initial_elements: {a_km: 6925.68, e: 0.0019, i_deg: 35.008, raan_deg: 3.006, argp_deg: 0.0, nu_deg: 0.0}
  mass_kg: 4.0
  drag_area_m2: 0.03
  cd: 2.2
  srp_area_m2: 0.03
  cr: 1.5

chaser:
  # Paper: P-POD separation (~2 m/s) "induces a change of 2.65 km semi-major axis and 0.00043
  # eccentricity in the chaser orbit": applied to the target's osculating elements at t = 0.
  separation: {delta_a_km: 2.65, delta_e: 0.00043}
  mass_kg: 4.0
  drag_area_m2: 0.03
  cd: 2.2
  srp_area_m2: 0.03
  cr: 1.5
  thruster:
    thrust_n: 0.006             # 6 mN (paper says 6 uN: a slip, see DEVELOPERS.md)
    isp_s: 100.0
    power_w: 20.0
    total_impulse_n_s: 270.0    # -> dV_max = 67.5 m/s on 4 kg
    max_firing_s: 900.0         # 15 minutes
  battery:
    capacity_wh: 45.0
    initial_soc: 1.0
    min_soc: 0.3
    bus_load_w: 5.0
    solar_power_sun_pointing_w: 14.0   # two body-fixed wings, sun-pointing while charging
    solar_power_firing_w: 0.0          # off-pointing while firing

force_model:
  gravity: {model: egm96, degree: 20, order: 20}
  drag:
    model: nrlmsise00
    f107_sfu: 150.0
    f107a_sfu: 150.0
    ap: 15.0
    ap_mode: three_hourly       # NRLMSISE-00 switch 9 = -1, all seven ap values = ap
  srp: {p_1au_n_m2: 4.56e-6, shadow: conical}
  third_body: {sun: true, moon: true}

integrator:
  rtol: 1.0e-12
  atol_m: 1.0e-4

gnss:
  rate_s: 60.0
  sigma_pos_m: 5.0
  sigma_vel_m_s: 0.05
  outages: []                   # list of {start_days, end_days, spacecraft: target|chaser|both}

truth_log:
  rate_s: 600.0                 # truth states in the log (keep it small)

ground:
  contacts:
    mode: cadence               # cadence | stations
    mean_interval_min: 175.0
    jitter_min: 20.0
    duration_min: 8.0
    stations:
      - {name: tainan, lat_deg: 22.99, lon_deg: 120.22, alt_km: 0.05, min_elevation_deg: 10.0}
  processing_latency_s: 600.0
  uplink:
    key_env: EPG_UPLINK_KEY      # hex key read from this environment variable if set; never logged
    # else the key file ~/.config/epg/uplink.key (created with a random key if missing);
    # set key_file: PATH to use another one (it must exist)
    window: 64                  # accepted sequence-number window
    key_id: ground-key-1

flight:
  commissioning_days: 30.0
  circumnavigation_days: 30.0
  desired:                      # Paper: Delta OE_des = (da, de, di, dRAAN, du)
    delta_a_km: 0.0
    delta_e: 0.001
    delta_i_deg: 0.02
    delta_raan_deg: 0.0
    delta_u_deg: 0.0
    # Phase of the relative e-vector measured from the relative i-vector (Delta i, sin i dRAAN),
    # at the end of the ellipse setup: 0 = parallel (radial and cross-track never vanish
    # together: passively safe). J2 turns the e-vector +8.8 deg/day against the i-vector, so
    # -13 deg makes them parallel 1.5 days into circumnavigation (middle of the nominal 3 days).
    e_direction_deg: -13.0
    cancel_j2_drift: true       # add the drift-free Delta a (about -7 m for 0.02 deg of Delta i)
  approach_distance_km: 50.0
  charging_orbits: 1.0          # at least one full orbit of charging between firings
  stale_data_limit_min: 700.0   # several missed uplinks -> stop firing
  guidance:                     # flight/guidance/config.py GuidanceConfig documents each key
    raan_phase_days: 30.0       # coast at the RAAN hold level (longer: less dV, longer RPO)
    max_hold_offset_km: 20.0
    approach_reserve_km: 25.0   # along-track offset the RAAN phase aims at
    approach_days: 2.0
    centring_days: 1.0
    setup_lead_days: 1.5        # RAAN end -> circumnavigation, for aiming the e-vector early
    setup_days: 1.0             # ellipse setup: the e-vector aim is for this long after its start
    setup_handover_days: 5.0    # a setup this long hands the centre over to keeping once e and i hold (0: never)
    e_cor_mode: pair            # pair (+S/-S half an orbit apart) | paper (t_e and two t_e/2)
    double_duty: true           # along-track firings placed to also build the e-vector (false: the paper)
    fix_raan_in_i_cor: true
    min_burn_s: 2
    da_tol_m: 6.0
    i_tol_deg: 0.0015
    e_tol: 4.0e-5
    centre_tol_km: 1.5
    planning_lead_s: 300.0
    telemetry_interval_s: 1800.0
  keeping:                      # ellipse keeping in circumnavigation (flight/guidance/keeping.py); enabled: false = none
    enabled: true
    min_rw_separation_km: 1.5   # e/i deadband sized so the mean radial-cross-track separation stays above this
    deadband_margin_deg: 5.0    # turn the i-vector this far inside the deadband (a reset takes hours)
    centre_tol_km: 1.0          # along-track centre kept within this
    da_tol_m: 4.0               # Delta a trim tolerance
    guard_min_range_km: 0.5     # collision-risk guard: predicted range below this within the horizon
    guard_horizon_days: 1.0
    avoid_drift_km_per_day: 2.0 # avoidance: along-track drift away from the target
    reset_vector: i             # i: turn the i-vector (cheaper, measured) | e: turn the e-vector back
