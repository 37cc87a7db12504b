# The paper's bridge 1 with its Table 3 VEDs, paper calibration (xi_T as reported in the
# paper), first mode, damper stiffness left out: equal to
# paper_scenario('paper_bridge_1', True, 'paper').
description: paper bridge 1 with 4 VEDs (paper calibration)
bridge: paper_bridge_1
damping:
  source: given
dampers: paper
solver:
  n_modes: 1
  model: linearised
  convention: paper
  include_damper_stiffness: false
