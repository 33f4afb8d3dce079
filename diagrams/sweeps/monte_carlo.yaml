# Monte Carlo over the approach and the friction around the thesis worst case
# (docksim sweep diagrams/sweeps/monte_carlo.yaml).
#
# Centred on the thesis case as an approach (docs/sweeps.md): 20 mm in front of the
# mouth, y_D = -75 mm, yaw +7.5°, 0.1 m/s.  The spreads are assumptions for a docking
# GNC's end-of-approach dispersions, not thesis values; the friction coefficients of
# Vespel on aluminium are spread log-uniformly around the thesis's 0.15 / 0.10.
description: >
  Closing speed, lateral offsets and velocities, misalignments, angular rates and
  friction coefficients drawn around the thesis worst case; 300 draws.
base:
  file: ../numerical.yaml
  name: Defaults
set:
  duration: 8.0                              # [s]
samples: 300
seed: 20140601
distributions:
  initial.closing_speed: !Uniform { min: 0.05, max: 0.15 }                          # [m/s]
  initial.lateral_offset[0]: !Normal { mean: -0.075, std: 0.02, min: -0.105, max: -0.02 }  # y_D [m]
  initial.lateral_offset[1]: !Normal { mean: 0.0, std: 0.01, min: -0.03, max: 0.03 }     # z_D [m]
  initial.lateral_velocity[0]: !Normal { mean: 0.0, std: 0.003, min: -0.01, max: 0.01 }  # [m/s]
  initial.lateral_velocity[1]: !Normal { mean: 0.0, std: 0.003, min: -0.01, max: 0.01 }  # [m/s]
  initial.misalignment_deg[1]: !Normal { mean: 0.0, std: 2.0, min: -6.0, max: 6.0 }      # pitch [deg]
  initial.misalignment_deg[2]: !Normal { mean: 7.5, std: 3.0, min: -2.0, max: 15.0 }     # yaw [deg]
  initial.angular_velocity[1]: !Normal { mean: 0.0, std: 0.002, min: -0.006, max: 0.006 }  # [rad/s]
  initial.angular_velocity[2]: !Normal { mean: 0.0, std: 0.002, min: -0.006, max: 0.006 }  # [rad/s]
  contact.mu_static: !LogUniform { min: 0.10, max: 0.25 }                            # [-]
  contact.mu_dynamic: !LogUniform { min: 0.05, max: 0.095 }                          # [-], below μ_s
report:
  envelope_axes:
    - ["initial.lateral_offset[0]", "initial.misalignment_deg[2]"]
    - ["initial.closing_speed", "initial.lateral_velocity[0]"]
    - ["contact.mu_static", "initial.misalignment_deg[1]"]
