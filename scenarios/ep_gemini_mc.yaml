# EP-Gemini Monte Carlo scenario (issue 11): the default scenario (base: ep_gemini, same
# numbers) plus the nominal dispersions of a 3U resistojet CubeSat pair. Every drawn value
# is the truth's: the flight software and the ground keep the nominal values.
# Run: epg campaign ep_gemini_mc --runs 100 [--faults PROFILE]
base: ep_gemini
scenario:
  name: ep_gemini_mc

dispersions:
  per_run:                      # drawn once per run from the run seed (interfaces/faults.py)
    # Mass: a 3U is weighed before delivery to ~10 g, but propellant loading of a
    # butane/water resistojet varies by a few percent of ~0.28 kg: 1 % (40 g) one sigma.
    target.mass_kg: {sigma: 0.04}
    chaser.mass_kg: {sigma: 0.04}
    # Drag area: 0.03 m^2 is one 10 x 30 cm face; the mean projected area of a 3U box
    # over all attitudes is 0.035 m^2 (surface / 4), and body-fixed wings add more: an
    # unmodelled attitude changes it by ~10-15 %: 10 % one sigma, each spacecraft on its
    # own (this is the differential drag of issue 11: 1.5x broke the ellipse).
    target.drag_area_m2: {sigma_fraction: 0.10}
    chaser.drag_area_m2: {sigma_fraction: 0.10}
    # Cd of a flat plate / box in free molecular flow at 450-550 km: 2.0-2.5
    # (Moe & Moe, Planet. Space Sci. 2005; Vallado's 2.2 is the usual nominal): 5 %.
    target.cd: {sigma_fraction: 0.05}
    chaser.cd: {sigma_fraction: 0.05}
    # SRP: same area uncertainty as drag; Cr 1.5 +- 0.1 (solar-cell/aluminium mix, 1.2-1.8).
    target.srp_area_m2: {sigma_fraction: 0.10}
    chaser.srp_area_m2: {sigma_fraction: 0.10}
    target.cr: {sigma: 0.1}
    chaser.cr: {sigma: 0.1}
    # P-POD separation: the deployer spring gives 1-2 m/s with ~10 % spread between
    # units (NanoRacks / ISIPOD specifications); Delta a and Delta e scale with it.
    chaser.separation.delta_a_km: {sigma_fraction: 0.10}
    chaser.separation.delta_e: {sigma_fraction: 0.10}
    # Solar activity over a mission: F10.7 from solar minimum to a strong maximum,
    # 70-250 sfu (NOAA SWPC, cycles 24-25; the range issue 11 asks for), F10.7A = F10.7;
    # Ap from quiet to active, 4-30 (NOAA, yearly means of cycle 24-25).
    force_model.drag.f107_f107a_sfu: {uniform: [70.0, 250.0]}
    force_model.drag.ap: {uniform: [4.0, 30.0]}
    # GNSS: CubeSat receivers (e.g. NovAtel OEM719, SkyFox piNAV) quote 1.5-10 m, 0.03-0.1 m/s
    gnss.sigma_pos_m: {uniform: [3.0, 8.0]}
    gnss.sigma_vel_m_s: {uniform: [0.03, 0.08]}
    # Resistojet: thrust-stand calibration and feed-pressure spread ~3 % (level bias),
    # Isp set by the heater temperature ~5 %; thrust axis alignment plus attitude-control
    # error of a 3U ADCS ~1 deg (cone angle, its clock angle uniform).
    thruster.level_bias_fraction: {sigma: 0.03}
    thruster.isp_bias_fraction: {sigma: 0.05}
    thruster.pointing_bias_deg: {sigma: 1.0}
  per_firing:                   # one-sigma, drawn per firing from (run seed, burn id)
    thruster.level_sigma_fraction: 0.03   # firing-to-firing thrust noise (issue 11: e.g. 3 %)
    thruster.pointing_sigma_deg: 0.5      # attitude jitter while thrust-pointing
  per_contact:                  # one-sigma, drawn per contact from (run seed, contact index)
    # Contact time jitter on top of the cadence grid's own 20-min spread: a pass starts
    # when the station acquires the signal. Ground-station schedulers book passes from
    # TLE-based predictions, whose along-track error for a LEO CubeSat grows ~1-2 km a day
    # (Vallado & Crawford, AIAA 2008-6770): 7.6 km/s gives ~10-30 s a day, plus the
    # receiver's acquisition and lock time (~10-60 s for S/UHF CubeSat stations, e.g. SatNOGS
    # / KSAT-lite): 60 s one sigma.
    ground.contact_start_sigma_s: 60.0
