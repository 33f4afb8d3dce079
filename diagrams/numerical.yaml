# Named scenarios for the numerical docking diagram (docksim numerical --scenario NAME).
# Each entry is applied over the defaults in docksim_drake/scenario.py (the thesis's
# parameters, docs/physics.md §2); state only what changes.  SI units: m, kg, s, rad/s; angles in
# `!Rpy {deg: ...}` and `misalignment_deg` are degrees.

# The schema defaults, unchanged: the default `initial` is an
# aligned approach, 20 mm in front of the mouth, on the axis, at 0.1 m/s.
Defaults: {}

# The thesis's worst case (thesis §6.1, Tables 3.2/3.3): world poses and body velocities
# exactly as the thesis gives them.  The probe tip starts 20 mm in front of the mouth
# plane, 75 mm off the drogue axis, the chaser yawed 7.5° and closing at 0.1 m/s.
ThesisWorstCase:
  initial: !WorldPoses
    chaser:
      X_W:
        translation: [-3.0651, -0.3331, 0.0]   # [m]
        rotation: !Rpy { deg: [0.0, 0.0, 7.5] }
      v_B: [0.1, 0.0, 0.0]                     # [m/s], chaser body axes
      w_B: [0.0, 0.0, 0.0]                     # [rad/s]
    target:
      X_W:
        translation: [0.0, 0.0, 0.0]           # [m]
        rotation: !Rpy { deg: [0.0, 180.0, 0.0] }
      v_B: [0.0, 0.0, 0.0]
      w_B: [0.0, 0.0, 0.0]

# On the axis, aligned, 0.1 m/s: straight down the drogue onto the base.
HeadOn:
  initial: !Approach
    axial_gap: 0.020                 # [m] in front of the mouth plane
    lateral_offset: [0.0, 0.0]       # [m] (y, z) in D
    misalignment_deg: [0.0, 0.0, 0.0]
    closing_speed: 0.1               # [m/s]

# Off nominal in all three axes: offset in y and z, misaligned in pitch and yaw,
# a small lateral drift and tumble.
OffNominal:
  initial: !Approach
    axial_gap: 0.030                 # [m]
    lateral_offset: [0.040, -0.030]  # [m] (y, z) in D
    misalignment_deg: [0.0, 3.0, -4.0]
    closing_speed: 0.08              # [m/s]
    lateral_velocity: [-0.002, 0.001]  # [m/s] (y, z) in D
    angular_velocity: [0.0, 0.002, -0.001]  # [rad/s] chaser body axes
