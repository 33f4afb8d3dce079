# Named scenarios for the numerical docking diagram (docksim numerical --scenario NAME).
# Each entry is applied over the defaults in docksim_drake/model/scenario.py (the thesis's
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

# The thesis worst case with a flexible probe (docs/physics.md §10), the thesis's named
# future work: the 230 mm probe as an aluminium tube, 40 mm outer and 30 mm inner
# diameter (docksim's choice: the thesis gives only the length and the 25 mm tip), in
# 8 segments.  The first bending mode (663 Hz) is stiff for an explicit integrator:
# radau3 (L-stable) at accuracy 1e-5 (peaks within 3e-5 of accuracy 1e-6).
FlexibleThesis:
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
  probe:
    flexible:
      segments: 8                  # [-]
      outer_diameter: 0.040        # [m]
      inner_diameter: 0.030        # [m]
      youngs_modulus: 68.0e+9      # [Pa], aluminium (thesis §3.4)
      density: 2700.0              # [kg/m³], aluminium
      damping_ratio: 0.02          # [-], structural, first bending mode
  simulator_config:
    integration_scheme: radau3
    max_step_size: 0.02            # [s]
    accuracy: 1.0e-5               # [-]
    use_error_control: true

# FlexibleThesis's tube as a quasi-static probe (docs/physics.md §10.1, "The quasi-static
# probe"): its tip compliance, L³/3EI across and L/EA along, in series with the contact,
# without the tube's inertia.  No bending mode to resolve: the rigid probe's integrator
# and speed, and the chain's peaks within 10 % (tests/test_flexible_probe.py).
QuasiStaticThesis:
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
  probe:
    flexible:
      model: quasi_static
      outer_diameter: 0.040        # [m]
      inner_diameter: 0.030        # [m]
      youngs_modulus: 68.0e+9      # [Pa], aluminium (thesis §3.4)

# A yawed approach in which the probe shaft strikes the drogue's mouth lip while the
# tip is inside the cone (docs/physics.md §10.2): the shaft, 20 mm in radius, is a contact.
ShaftStrike:
  probe:
    shaft:
      radius: 0.020                # [m]
  initial: !Approach
    axial_gap: 0.020                 # [m] in front of the mouth plane
    lateral_offset: [0.060, 0.0]     # [m] (y, z) in D
    misalignment_deg: [0.0, 0.0, -30.0]
    closing_speed: 0.1               # [m/s]

# HeadOn with the soft-capture latches (docs/physics.md §10.3): the run ends `captured`
# when the latches close behind the capture ring, not when the tip docks.
HeadOnCapture:
  capture: {}                        # The defaults: ring 0.5 mm above the tip on the base, 25.2 N to pass
  initial: !Approach
    axial_gap: 0.020                 # [m] in front of the mouth plane
    lateral_offset: [0.0, 0.0]       # [m] (y, z) in D
    misalignment_deg: [0.0, 0.0, 0.0]
    closing_speed: 0.1               # [m/s]

# The thesis worst case with a compliant drogue mount (docs/physics.md §10.4): a 5 kg
# drogue on a 50 Hz, 5 %-damped 6-DOF spring-damper at D (docksim's choice; the thesis's
# remedy for a rig that cannot follow a stiff contact is compliance in the chain, §2).
CompliantMountThesis:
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
  drogue:
    mount:
      mass: 5.0                                  # [kg]
      inertia: [0.05, 0.05, 0.05]                # [kg m²] about D
      stiffness: [4.935e+5, 4.935e+5, 4.935e+5]  # [N/m]: (2π 50 Hz)² · 5 kg
      damping: [157.1, 157.1, 157.1]             # [N s/m]: 2 · 0.05 · √(k m)
      torsional_stiffness: [4935.0, 4935.0, 4935.0]  # [N m/rad]: (2π 50 Hz)² · 0.05 kg m²
      torsional_damping: [1.571, 1.571, 1.571]   # [N m s/rad]
