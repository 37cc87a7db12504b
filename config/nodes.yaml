# Parameters of the three nodes (ROS 2 parameters file). Floats carry a decimal point:
# rclpy types a parameter from its default, so 20 for a float parameter is rejected.
# use_sim_time is left to the launch file / ved_bridge_graph.
# Units and ranges: docs/TOPICS.md.

train_publisher:
  ros__parameters:
    train: HSLM-A8                 # HSLM-A1..A10, or a train file (.yaml / .csv)
    speed_kmh: 286.5
    # schedule_trains: [HSLM-A8, HSLM-A2]     # per passage, used in turn
    # schedule_speeds_kmh: [286.5, 218.9]
    passages: 1                    # 0: no end
    interval_s: 10.0
    start_delay_s: 1.0
    min_subscribers: 1
    # subscribed before the first passage (node or node:/topic): the simulator, and the
    # monitor that judges it (a passage it never heard described gets no verdict)
    wait_for_nodes: [bridge_simulator, 'compliance_monitor:/train/passage',
                     'compliance_monitor:/bridge/passage_peaks']
    wait_for_recorder: false       # true: and mcap_recorder to every recorded topic
    publish_period_s: 0.005
    publish_clock: false           # true: this node drives /clock (sim time)
    real_time_factor: 1.0
    clock_step_s: 0.01
    clock_start_s: 0.0             # 0: the wall time at start
    axle_events_topic: /train/axle_events
    passage_topic: /train/passage

bridge_simulator:
  ros__parameters:
    scenario_file: bridge_1_veds.yaml
    output_rate_hz: 200.0
    publish_period_s: 0.01
    latency_budget_s: 0.05
    future_bound_s: 10.0
    max_catch_up_s: 30.0
    passage_gap_s: 2.0
    max_axle_wait_s: 2.0           # wall s a sample waits for a described axle (at most 5)
    max_open_passages: 16
    status_period_s: 1.0
    axle_events_topic: /train/axle_events
    passage_topic: /train/passage
    acceleration_topic: /bridge/midspan/acceleration
    displacement_topic: /bridge/midspan/displacement
    passage_peaks_topic: /bridge/passage_peaks

compliance_monitor:
  ros__parameters:
    scenario_file: bridge_1_veds.yaml   # span and n0, n3 from its bridge; '' to use below
    # with a scenario_file these three are its bridge's (given values are not used): here
    # those of bridge 1, as the node shows them
    span_m: 30.0
    first_frequency_hz: 3.183098861837907
    third_frequency_hz: 28.64788975654116
    track_form: ballasted          # or direct_fastening
    acceleration_limit_m_per_s2: 0.0    # 0: EN 1990 value of the track form
    displacement_limit_m: 0.0           # 0: span / 600
    warn_fraction: 0.8
    clear_fraction: 0.9
    hold_time_s: 1.0
    stale_timeout_s: 2.0
    diagnostic_period_s: 1.0
    check_period_s: 0.05
    lowpass: false
    lowpass_order: 4
    use_exact_peaks: true          # false: judge the streams, with axle_events_topic set
    peaks_wait_s: 10.0             # wall s; at least 6 (> the simulator's max_axle_wait_s)
    future_bound_s: 2.0            # samples stamped further ahead of the clock are refused
    max_gap_periods: 3.0           # longest gap in a stream window [sample periods]
    max_open_windows: 32           # passages watched at once; more shed the oldest
    acceleration_topic: /bridge/midspan/acceleration
    displacement_topic: /bridge/midspan/displacement
    passage_topic: /train/passage
    axle_events_topic: ''          # e.g. /train/axle_events: needed for stream verdicts
    passage_peaks_topic: /bridge/passage_peaks
    verdict_topic: /compliance/verdict
