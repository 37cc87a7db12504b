# Written by bench/make_fe_export_example.py from the closed form of two equal
# continuous spans (docs/FE_EXPORT.md): what an FE program would export.
format: ved-bridge fe modes v1
name: two continuous 20 m spans (FE export example)
shapes_csv: shapes.csv
support_positions_m: [0.0, 20.0, 40.0]
sensor_positions_m: [10.0, 30.0]
section:
  bending_stiffness_n_m2: 3.000000e+10
  mass_per_length_kg_per_m: 15000.0
rotation_sign: 1
max_relative_fit_error: 0.001
modes:
  - label: antisymmetric, beta L = 3.1416
    frequency_hz: 5.553603672697958
    damping_ratio: 0.01
    modal_mass_kg: 300000
  - label: symmetric, beta L = 3.9266
    frequency_hz: 8.675788858039951
    damping_ratio: 0.01
    modal_mass_kg: 263416.7315
  - label: antisymmetric, beta L = 6.2832
    frequency_hz: 22.21441469079183
    damping_ratio: 0.01
    modal_mass_kg: 300000
  - label: symmetric, beta L = 7.0686
    frequency_hz: 28.115112826103605
    damping_ratio: 0.01
    modal_mass_kg: 262311.9801
