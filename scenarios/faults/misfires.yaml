# Fault profile (issue 11): one firing in five is accepted by the thruster but not
# executed (valve or heater fault: started/stopped events with zero delta-v), and one in
# five of the others stops after half its commanded time. Which firings: counter draws of
# (run seed, burn id), so a re-flown run misfires the same ones.
# Run: epg run ep_gemini --faults misfires
faults:
  - {kind: misfire, probability: 0.2}
  - {kind: cut_short, probability: 0.2, fraction: 0.5}
