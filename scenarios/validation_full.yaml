# Truth-simulator validation case (issue 3): the paper's target, full force model.
# Compared against satkit with the same settings in tests/physics.
case:
  name: validation_full
  epoch_utc: "2024-06-01T00:00:00Z"

spacecraft:
  # Osculating GCRF state of the paper's target: a = 6925.68 km, e = 0.0019, i = 35.008 deg,
  # RAAN = 3.006 deg, argp = nu = 0, mu = 3.986004415e14.
  r_gcrf_m: [6903009.9152534, 362496.2909645, 0.0]
  v_gcrf_m_s: [-326.4765417, 6217.0865210, 4360.5445464]
  mass_kg: 4.0
  drag_area_m2: 0.03
  cd: 2.2
  srp_area_m2: 0.03
  cr: 1.5

force_model:
  gravity: {model: egm96, degree: 20, order: 20}
  drag:
    model: nrlmsise00
    f107_sfu: 150.0
    f107a_sfu: 150.0
    ap: 15.0
    ap_mode: three_hourly       # switch 9 = -1, all seven ap values = 15
  srp: {p_1au_n_m2: 4.56e-6, shadow: conical}
  third_body: {sun: true, moon: true}
  # no tides, no relativity

integrator:
  rtol: 1.0e-12
  atol_m: 1.0e-4

output:
  step_s: 60.0
