"""The command line (`docksim`, docs/architecture.md §1): flags, exit codes, printing;
`main.py` the commands, `bench.py` the benchmark."""
