# A viaduct of three simply supported spans end to end (physics/viaduct.py): the paper's
# bridge 1 with its Table 3 VEDs, bridge 2 without dampers, bridge 1 again without, 0.5 m
# between the spans. The train crosses them in turn; the live graph publishes each span's
# streams and exact peaks (span 1 on today's topics, span k under /bridge/span_k/) and judges
# each span (docs/TOPICS.md, Viaduct).
description: three-span viaduct (paper bridge 1 with VEDs, bridge 2, bridge 1)
damping:
  source: given
solver:
  n_modes: 1
  model: linearised
viaduct:
  spans:
    - bridge: paper_bridge_1
      dampers: paper
      solver:
        n_modes: 1
        convention: paper
        include_damper_stiffness: false
    - paper_bridge_2
    - paper_bridge_1
  gaps_m: [0.5, 0.5]
