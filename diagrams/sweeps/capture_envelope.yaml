# Capture envelope around the thesis worst case (docksim sweep diagrams/sweeps/capture_envelope.yaml).
#
# The thesis case as an approach (docs/sweeps.md): the probe tip 20 mm in front of the
# mouth plane, 75 mm off the drogue axis (y_D = -0.075 m), the chaser yawed +7.5°
# (towards the axis), closing at 0.1 m/s, the thesis's spacecraft, probe and drogue
# (the `Defaults` scenario of diagrams/numerical.yaml).  The grid spans the drogue
# mouth: beyond |y_D| ≈ 0.108 m the tip (R_p = 25 mm) would start inside the 133 mm
# mouth lip.  Two refinement rounds bisect the cells whose corners disagree on docked.
description: >
  Lateral offset (y in the drogue frame) × yaw misalignment of the chaser around the
  thesis worst case (y = -75 mm, yaw = +7.5°, 0.1 m/s), refined twice at the capture boundary.
base:
  file: ../numerical.yaml          # relative to this file
  name: Defaults
set:
  duration: 8.0                    # [s]; an approach that has not docked by then is a timeout
grid:
  initial.lateral_offset[0]: [-0.105, -0.09, -0.075, -0.06, -0.045, -0.03, -0.015, 0.0]   # y_D [m]
  initial.misalignment_deg[2]: [-15.0, -11.25, -7.5, -3.75, 0.0, 3.75, 7.5, 11.25, 15.0]  # yaw [deg]
refine: 2
