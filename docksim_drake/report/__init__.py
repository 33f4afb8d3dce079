"""What a person reads or looks at (docs/architecture.md §1, §7): the run report and its
HIL section, the rig's requirements, the verification report, the Meshcat scenes and
the diagram renders."""
