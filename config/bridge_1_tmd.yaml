# The paper's bridge 1 without VEDs, with one tuned mass damper at mid-span: 2 % of the first
# modal mass m L / 2 (7500 kg), Den Hartog tuning to the deck's first mode (f = 1 / (1 + mu),
# zeta = sqrt(3 mu / (8 (1 + mu)^3))). An example, not a design: physics/tmd.py.
description: paper bridge 1 with a Den Hartog TMD (mu = 0.02, mid-span)
bridge: paper_bridge_1
damping:
  source: given
tmd:
  station_m: 15.0
  mass_ratio: 0.02
  tuning: den_hartog
solver:
  n_modes: 1
  model: linearised
