# The paper's bridge 1 (Table 1) without dampers: first mode, damping as given in Table 1.
description: paper bridge 1 without VEDs
bridge: paper_bridge_1
damping:
  source: given
dampers: null
solver:
  n_modes: 1
  model: linearised
