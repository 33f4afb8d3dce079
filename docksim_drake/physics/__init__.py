"""Pure functions of the physics (docs/architecture.md §1, docs/physics.md): the drogue
geometry and the detectors' arithmetic, the contact law, relative and rig kinematics,
the Stewart platform's kinematics, impacts and events, the named vector layouts.
Floats and arrays in and out: no Drake systems, no state."""
