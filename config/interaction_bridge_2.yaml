# The paper's bridge 2 without dampers, with vehicle-bridge interaction (docs/INTERACTION.md):
# every axle carries the AVE S-103 / ICE 3 coach's per-axle share, scaled to its load. Offline
# commands only (ved-bridge passage / sweep); the live simulator refuses a vehicle section.
description: paper bridge 2 without VEDs, ICE 3 coach interaction
bridge: paper_bridge_2
damping:
  source: given
dampers: null
solver:
  n_modes: 1
  model: linearised
vehicle:
  model: ice3
