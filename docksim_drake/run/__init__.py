"""Running a scenario (docs/architecture.md §1, §6): the build-once runners of the two
diagrams, their results, the HIL run's numerical reference and delay budget, real-time
pacing, and the run folder (its writer and its schema)."""
