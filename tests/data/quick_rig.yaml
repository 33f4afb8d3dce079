# A quick first contact (the tip 2 mm in front of the mouth plane, 100 mm off the axis,
# at 0.1 m/s: it touches the cone at 0.122 s) on the DefaultThesis rig (a torque range
# of 2 kN m: this impact's lever about S is longer than the thesis run's).  The HIL
# tests put their own entries after it, over `*quick` and `*quick_rig`
# (tests/test_hil_safety.py, tests/test_fused_loop.py).
Quick: &quick
  duration: 0.15
  initial: !Approach
    axial_gap: 0.002
    lateral_offset: [0.100, 0.0]
    closing_speed: 0.1
  rig: &quick_rig
    name: Quick
    seed: 1
    hexapod:
      ideal: false
      servo: {natural_frequency_hz: 100.0, damping_ratio: 0.7}
      velocity_limit: 0.5
      acceleration_limit: 300.0
    sensor:
      ideal: false
      bias: [0.2, 0.2, 0.2, 2.0, 2.0, 2.0]
      noise_std: [0.1, 0.1, 0.1, 1.0, 1.0, 1.0]
      cutoff_hz: 1000.0
      sample_rate_hz: 7000.0
      resolution: [0.05, 0.05, 0.05, 0.5, 0.5, 0.5]
      range: [2000.0, 2000.0, 2000.0, 6000.0, 6000.0, 6000.0]
    contact_gate_N: 10.0
    latency: {command_samples: 1, measurement_samples: 1}
