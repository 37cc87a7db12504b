"""
Physics of the VED-retrofitted deck, free of ROS.

Modules: ``trains`` (HSLM-A, user trains), ``bridge`` (deck, presets), ``dampers`` (Eq 1-3,
5c-5e, 8), ``modal`` (Eq 4-10 assembly), ``solver`` (exact moving-load response and peaks),
``extrema`` (exact maxima over the segments between events), ``eurocode`` (EN 1991-2 /
EN 1990 A2 rules), ``tmd`` (a tuned mass damper coupled to the modes), ``fluid_dampers``
(linear and nonlinear fluid viscous dampers), ``outputs`` (damper strokes and forces as exact
linear outputs), ``retrofit_comparison`` (VEDs, TMD and fluid dampers on one deck).
"""
