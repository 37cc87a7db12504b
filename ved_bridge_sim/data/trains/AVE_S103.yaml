# AVE S-103 (Siemens Velaro E, the ICE 3 family), one 8-coach unit: 32 axles, 200.3 m.
#
# Source: J. M. Goicolea (2014), "Simplified Mechanical Description of AVE S-103 - ICE3 Velaro E
# High Speed Train", Universidad Politecnica de Madrid, https://oa.upm.es/43946/1/aves103_ice3.pdf,
# as transcribed in TTB-2D (D. Cantero, SoftwareX 20, 2022, doi:10.1016/j.softx.2022.101253,
# github.com/DanielCanteroNTNU/TTB-2D, files TrainProp_AVE_S103_ICE3_Velaro_E_C1/C2367/C45/C8.m).
# Per coach: bogie pivots 17.375 m apart, bogie wheelbase 2.5 m, 3.7 m from a pivot to the coach
# end (4.76 m at the two driving ends); body 47.8 t (coaches 4 and 5: 41.2 t), bogie 3.5 t,
# wheelset 1.8 t. Axle positions: TTB-2D's layout rule (B43_ModelGeometry.m: the next coach's
# first axle is 17.375 + 3.7 + 3.7 = 24.775 m behind). Static axle loads: rigid-body statics with
# the body's centre of gravity midway between the pivots (as TTB-2D's B47_VehStaticLoads.m gives
# for these files), (m_body / 4 + m_bogie / 2 + m_wheelset) g with g = 9.81 m/s^2: 152.1 kN
# (coaches 4, 5: 135.9 kN). Derived values, not measured axle loads;
# test/physics/test_trains_data.py
# re-derives them from the source's masses and geometry.
name: AVE_S103
coach_length_m: 24.775
source: Goicolea 2014 (UPM, oa.upm.es/43946) via TTB-2D (Cantero 2022)
axles:
  - {offset_m: 0.000, load_n: 152055.0}   # coach 1
  - {offset_m: 2.500, load_n: 152055.0}   # coach 1
  - {offset_m: 17.375, load_n: 152055.0}   # coach 1
  - {offset_m: 19.875, load_n: 152055.0}   # coach 1
  - {offset_m: 24.775, load_n: 152055.0}   # coach 2
  - {offset_m: 27.275, load_n: 152055.0}   # coach 2
  - {offset_m: 42.150, load_n: 152055.0}   # coach 2
  - {offset_m: 44.650, load_n: 152055.0}   # coach 2
  - {offset_m: 49.550, load_n: 152055.0}   # coach 3
  - {offset_m: 52.050, load_n: 152055.0}   # coach 3
  - {offset_m: 66.925, load_n: 152055.0}   # coach 3
  - {offset_m: 69.425, load_n: 152055.0}   # coach 3
  - {offset_m: 74.325, load_n: 135868.5}   # coach 4
  - {offset_m: 76.825, load_n: 135868.5}   # coach 4
  - {offset_m: 91.700, load_n: 135868.5}   # coach 4
  - {offset_m: 94.200, load_n: 135868.5}   # coach 4
  - {offset_m: 99.100, load_n: 135868.5}   # coach 5
  - {offset_m: 101.600, load_n: 135868.5}   # coach 5
  - {offset_m: 116.475, load_n: 135868.5}   # coach 5
  - {offset_m: 118.975, load_n: 135868.5}   # coach 5
  - {offset_m: 123.875, load_n: 152055.0}   # coach 6
  - {offset_m: 126.375, load_n: 152055.0}   # coach 6
  - {offset_m: 141.250, load_n: 152055.0}   # coach 6
  - {offset_m: 143.750, load_n: 152055.0}   # coach 6
  - {offset_m: 148.650, load_n: 152055.0}   # coach 7
  - {offset_m: 151.150, load_n: 152055.0}   # coach 7
  - {offset_m: 166.025, load_n: 152055.0}   # coach 7
  - {offset_m: 168.525, load_n: 152055.0}   # coach 7
  - {offset_m: 173.425, load_n: 152055.0}   # coach 8
  - {offset_m: 175.925, load_n: 152055.0}   # coach 8
  - {offset_m: 190.800, load_n: 152055.0}   # coach 8
  - {offset_m: 193.300, load_n: 152055.0}   # coach 8
