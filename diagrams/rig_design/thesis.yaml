# What rig to buy for the thesis dockings (docksim rig-design diagrams/rig_design/thesis.yaml;
# docs/rig_design.md).  The cases are the HIL presets of diagrams/hil.yaml on the default
# rig (DefaultThesis's hexapod, sensor and latencies), the cheapest to run first: a rig is
# run case by case and stops at the first it fails.  The force interlock and the sensor's force range
# are raised to 1.5 × the head-on impact's 6.99 kN, so that the search is about the loop's
# dynamics; the margins say what the loads ask of them.
description: >
  The least demanding leg acceleration and speed limits and leg encoder step that reproduce a head-on
  impact through the base, the thesis worst case, an off-nominal docking and the capture
  envelope's worst docked case, for each
  compensation mode, with the default rig's other parts (100 Hz legs, 1 + 1 samples of
  latency, a 7 kHz sensor behind a 1 kHz anti-alias filter).  The leg bandwidth is not
  searched: `prediction` carries the command over a fixed horizon tuned for these
  delays, and a first run of this spec over 20–1700 Hz legs found passing not monotone
  in the bandwidth (100 Hz passes, 420 Hz and 1700 Hz legs fail the thesis case's shear
  by 8 %): the tuning belongs to the rig (docs/rig_design.md, "Monotonicity").
cases:
  - label: HeadOn                 # head on through the base: 6.99 kN for 12.6 ms, the hardest impact
    file: ../hil.yaml
    name: DefaultHeadOn
    # [s] the impact at 0.100–0.113 s and 17 ms of rebound; frictionless: the reference
    # does not slip on the base, and real legs slip it a little, which Coulomb friction
    # turns into μ·F_n ≈ 0.7 kN of shear and 0.3 kN of chatter at any rig of the range
    # (docs/physics.md §6.7, docs/rig_design.md).  This case tests the normal impact.
    set: {duration: 0.13, contact.mu_static: 0.0, contact.mu_dynamic: 0.0}
  - label: Thesis                 # the thesis worst case (Tables 3.2/3.3)
    file: ../hil.yaml
    name: DefaultThesis
  - label: OffNominal             # offset, misaligned, drifting: a three-dimensional docking
    file: ../hil.yaml
    name: DefaultOffNominal
  - label: EnvelopeWorst          # the capture envelope's worst docked case (docs/sweeps.md): y_D = −60 mm, no yaw
    file: ../hil.yaml
    name: DefaultOffNominal       # its default rig, the approach replaced
    set:
      initial.axial_gap: 0.02
      initial.lateral_offset: [-0.06, 0.0]
      initial.misalignment_deg: [0.0, 0.0, 0.0]
      initial.lateral_velocity: [0.0, 0.0]
      initial.angular_velocity: [0.0, 0.0, 0.0]
      initial.closing_speed: 0.1
      duration: 8.0               # [s] the reference docks at 4.02 s after 26 impacts
    # Held to its loads and its path, not its docking time: 26 impacts in a row make the
    # docking time chaotic, and even the ideal rig (IdealOffNominal's, no lag, no
    # latency) docks 60 % later than the continuous reference, its peaks within 0.3 %
    # and its tip within 0.47 mm RMS.  The friction chatter is held to the same fraction
    # of the peak shear as the other cases' 10 N of the thesis case's 3.77 kN: 15 N of
    # 5.59 kN (docs/rig_design.md, "The thesis rig design").
    tolerances: {docking_time_rel: 1.0, tip_rms_m: 0.002, friction_chatter_N: 15.0}
rig:                              # fixed on every case's rig
  rig.interlocks.contact_force_limit: 10500.0                                 # [N] 1.5 × 6.99 kN
  rig.sensor.range: [500.0, 500.0, 500.0, 10500.0, 10500.0, 10500.0]          # [N m ×3, N ×3] full scale
dimensions:                       # each a range; cheap: which end is cheaper to buy
  rig.hexapod.acceleration_limit: {min: 50.0, max: 450.0, cheap: low, grid: 5}            # [m/s²] leg acceleration
  rig.hexapod.encoder_resolution: {min: 0.0, max: 4.0e-6, cheap: high}                    # [m] leg encoder step
  rig.hexapod.velocity_limit: {min: 0.1, max: 0.5, cheap: low}                            # [m/s] leg speed
modes:                            # compensation modes, each searched on its own
  none: {}
  passivity: {}
  prediction:                     # CompensatedThesis's tuning (diagrams/hil.yaml): the pure delays of the
    set:                          # default rig's latencies, filter and hold (0.46 ms) and half a loop period
      rig.compensation_tuning.prediction_horizon_s: 0.00052    # [s]
search:
  grid: 3                         # coarse points per dimension (a dimension's own `grid` wins)
  refine: 1                       # rounds: finest steps 50 m/s², 1 µm and 0.1 m/s
compare:
  rigs:
    - {file: ../hil.yaml, name: DefaultThesis}
  table: ../../models/rig_thesis_table_5_1.yaml
