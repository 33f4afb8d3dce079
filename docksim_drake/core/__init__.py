"""The package's plumbing, below every layer (docs/architecture.md §1): typed errors,
the compiled-function cache, atomic output files, the package's data folders, signal
handling, progress bars and the YAML schema loader that names the field at fault."""
