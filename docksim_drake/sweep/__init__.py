"""Campaigns over many scenarios (docs/sweeps.md, docs/rig_design.md): the sweep's
spec, store, executors and report, and the rig design's search and report."""
