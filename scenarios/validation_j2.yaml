# J2-only twin of validation_full.yaml: point mass + J2 with the J2 axis along GCRF z
# (no Earth orientation), no drag, no SRP, no third bodies.
case:
  name: validation_j2
  epoch_utc: "2024-06-01T00:00:00Z"

spacecraft:
  r_gcrf_m: [6903009.9152534, 362496.2909645, 0.0]
  v_gcrf_m_s: [-326.4765417, 6217.0865210, 4360.5445464]
  mass_kg: 4.0
  drag_area_m2: 0.03
  cd: 2.2
  srp_area_m2: 0.03
  cr: 1.5

force_model:
  gravity: {model: j2, mu_m3_s2: 3.986004415e+14, j2: 1.08262668355e-3, re_m: 6378136.3, axis: gcrf_z}
  drag: null
  srp: null
  third_body: {sun: false, moon: false}

integrator:
  rtol: 1.0e-12
  atol_m: 1.0e-4

output:
  step_s: 60.0
