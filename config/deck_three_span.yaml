# Three continuous spans 20 + 25 + 20 m of prestressed concrete (ballasted track), pinned at
# the four supports: n0 = 6.2 Hz, inside EN 1991-2 Figure 6.10's range for the 25 m main span
# (3.4 to 8.5 Hz).
# ved-bridge deck --deck deck_three_span.yaml
name: three-span 20 + 25 + 20 m prestressed concrete
spans_m: [20.0, 25.0, 20.0]
bending_stiffness_n_m2: 6.0e10
mass_per_length_kg_per_m: 16000.0
damping_ratio: 0.01
deck_type: prestressed_concrete
modes: eurocode
sensors_m: [10.0, 32.5, 55.0]
