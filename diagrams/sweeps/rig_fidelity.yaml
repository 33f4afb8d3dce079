# Rig fidelity on the thesis case (docksim sweep diagrams/sweeps/rig_fidelity.yaml):
# how the hexapod's leg bandwidth and the command latency distort the docking that
# the HIL rig reproduces, against the numerical model on the same scenario (the
# reference, run once per distinct non-rig scenario).  The report maps the
# docking-time error, the peak-force error, the first impact's restitution ratio and
# the energy the loop injected over the grid.
description: >
  Leg servo natural frequency × command latency of the HIL rig on the thesis case,
  against the numerical reference.
model: hil
base:
  file: ../hil.yaml
  name: DefaultThesis
grid:
  rig.hexapod.servo.natural_frequency_hz: [10.0, 20.0, 40.0, 80.0, 160.0]   # [Hz]
  rig.latency.command_samples: [0, 1, 2, 5, 10]                              # 10 kHz loop samples
