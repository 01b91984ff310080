# The default scenario with contacts from ground-station geometry (one station in southern
# Taiwan, the default scenario's ground.contacts.stations) instead of the 175-minute cadence.
base: ep_gemini

scenario:
  name: ep_gemini_stations

ground:
  contacts:
    mode: stations              # cadence | stations

flight:
  stale_data_limit_min: 1000.0  # one station: passes stop for ~13 h a day, longer than 700 min
