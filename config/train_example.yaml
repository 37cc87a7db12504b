# A user train for train_publisher (train:=train_example.yaml): axle offsets behind the first
# axle [m] and axle loads [N]. CSV works too (columns offset_m, load_n).
name: example_emu
coach_length_m: 24.0
axles:
  - {offset_m: 0.0, load_n: 160000.0}
  - {offset_m: 2.7, load_n: 160000.0}
  - {offset_m: 17.0, load_n: 150000.0}
  - {offset_m: 19.7, load_n: 150000.0}
  - {offset_m: 24.0, load_n: 150000.0}
  - {offset_m: 26.7, load_n: 150000.0}
  - {offset_m: 41.0, load_n: 160000.0}
  - {offset_m: 43.7, load_n: 160000.0}
