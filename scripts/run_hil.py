#!/usr/bin/env python3
"""`docksim hil` as a script: python scripts/run_hil.py [--scenario NAME] [--set PATH=VALUE ...] [--out DIR] ..."""

import sys

from docksim_drake.cli.main import main

if __name__ == "__main__":
    sys.exit(main(["hil", *sys.argv[1:]]))
