# The paper's bridge 1 without VEDs, with four linear fluid viscous dampers on the VEDs'
# Table 3 mounts (x = 2.4 m and L - x, theta = 1.05 rad, e = 1.5 m), 2.0 MN s/m each (an
# example value, not a product): they add c P^T P to C (Eq 4 without stiffness),
# physics/fluid_dampers.py.
description: paper bridge 1 with 4 linear fluid viscous dampers (2.0 MN s/m each)
bridge: paper_bridge_1
damping:
  source: given
fluid_dampers:
  n_dampers: 4
  position_m: 2.4
  inclination_rad: 1.05
  eccentricity_m: 1.5
  damping_coefficient_n_s_per_m: 2.0e6
  velocity_exponent: 1.0
solver:
  n_modes: 1
  model: linearised
