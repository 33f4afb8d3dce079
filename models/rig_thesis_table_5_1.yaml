# The HIL rig's preliminary hardware requirements from the thesis, Table 5.1
# (Bondoky 2014, §5.2.3: "preliminary - not final"), as a rig specification for
# `docksim report --rig FILE`.  Loaded into docksim_drake.report.requirements.RigSpec with
# Drake's yaml_load_typed: unknown keys are errors; a field left out or null is not
# checked.  SI units; axes are those of the drogue frame D (x_D along the drogue axis).
# Table 5.1 also names the data interfaces (EtherCAT or analogue signals), which the
# simulation does not check.
name: Thesis Table 5.1 (preliminary hardware requirements)
work_envelope: [0.300, 0.300, 0.300]   # [m] TCP travel along x, y, z: [300 300 300] mm
rotation_range_deg: [30.0, 30.0, 30.0] # [deg] rotation about each axis: 30°
contact_force: 4500.0                  # [N] contact force: 4.5 kN
speed: 0.1                             # [m/s] TCP positioning velocity: 0.1 m/s
acceleration: null                     # [m/s²] not in Table 5.1
positioning_accuracy: 0.0003           # [m] positioning accuracy in all axes: 0.3 mm
loop_rate: 10000.0                     # [Hz] the 10 kHz HIL loop (docs/physics.md §6)
