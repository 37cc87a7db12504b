"""
Physics of the retrofitted deck, free of ROS (numpy, scipy, numba).

The model (``trains``, ``track``, ``bridge``, ``dampers``, ``tmd``, ``fluid_dampers``,
``modal``, ``fractional``, ``fractional_eq3``, ``interaction``), its exact solution
(``solver``, ``extrema``, ``peak_proof``, ``kernels``, ``streaming``, ``outputs``), what is
computed from it (``sweep``, ``optimise``, ``retrofit_comparison``, ``compliance``,
``comfort``, ``eurocode``), and what every layer checks its inputs against
(``plausibility``, ``stamps``, ``yamlio``, ``scenario``). docs/ARCHITECTURE.md has one line
per module.
"""
