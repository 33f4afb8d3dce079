#!/usr/bin/env python3
"""Thin wrapper: the same as `docksim numerical ARGS...`."""

import sys

from docksim_drake.cli.main import main

if __name__ == "__main__":
    sys.exit(main(["numerical", *sys.argv[1:]]))
