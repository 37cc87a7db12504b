# Two continuous 25 m spans of prestressed concrete (ballasted track), pinned at the three
# supports: n0 = 4.9 Hz, inside EN 1991-2 Figure 6.10's range for 25 m (3.4 to 8.5 Hz).
# ved-bridge deck --deck deck_two_span.yaml
name: two-span 2 x 25 m prestressed concrete
spans_m: [25.0, 25.0]
bending_stiffness_n_m2: 7.0e10
mass_per_length_kg_per_m: 18000.0
# damping_ratio omitted: EN 1991-2 Table 6.6 at the mean span (1.0 % for 25 m)
deck_type: prestressed_concrete
modes: eurocode
# sensors_m omitted: every mid-span (12.5 m and 37.5 m)
