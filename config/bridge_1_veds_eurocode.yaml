# Bridge 1 with its Table 3 VEDs, the options the presets leave at the paper's choices:
# EN 1991-2 damping (Table 6.6 lower bound + Figure 6.15 interaction), every mode up to
# max(30 Hz, 1.5 n0, n3) (EN 1990 A2.4.4.2.1(4)P), the consistent reading of Eq 8-10 with
# the damper stiffness, and the "impose total damping" calibration: the dashpot scaled so that
# the first-mode total damping ratio is 3.86 % (the paper's reported xi_T).
description: paper bridge 1 with 4 VEDs, EN 1991-2 damping, Eurocode modes, xi_T imposed
bridge: paper_bridge_1
damping:
  source: en1991
  with_interaction: true
dampers: paper
solver:
  n_modes: eurocode
  model: linearised
  convention: consistent
  include_damper_stiffness: true
  imposed_total_damping_ratio: 0.0386
