# Short CI mission (issue 5): the default scenario, but the chaser separates with no
# Delta a and no Delta e, so after a 0.3-day commissioning it is where the approach phase
# ends (co-located, Delta a = 0): the controller flies the ellipse setup (i_cor, e_cor,
# centring) and must reach Delta e = 0.001, Delta i = 0.02 deg with every firing rule kept.
# Gravity 8x8 instead of 20x20 to keep CI fast (the guidance does not depend on it).
base: ep_gemini

scenario:
  name: short_setup
  duration_days: 3.0

chaser:
  separation: {delta_a_km: 0.0, delta_e: 0.0}

force_model:
  gravity: {model: egm96, degree: 8, order: 8}

flight:
  commissioning_days: 0.3
  keeping: null                 # no ellipse keeping here, whatever the default does (short_keeping tests it)
