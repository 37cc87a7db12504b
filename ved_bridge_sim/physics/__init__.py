"""
Physics of the retrofitted deck, free of ROS (numpy, scipy, numba).

The model (``trains``, ``track``, ``bridge``, ``dampers``, ``modal``, ``fractional``,
``fractional_eq3``, ``interaction``), its exact solution (``solver``, ``extrema``,
``kernels``, ``streaming``), what is computed from it (``sweep``, ``optimise``,
``compliance``, ``comfort``, ``eurocode``), and what every layer checks its inputs against
(``plausibility``, ``stamps``, ``yamlio``, ``scenario``). docs/ARCHITECTURE.md has one line
per module.
"""
