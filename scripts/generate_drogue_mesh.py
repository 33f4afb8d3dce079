#!/usr/bin/env python3
"""Regenerates models/drogue.obj, the drogue's visual mesh, from the drogue profile of
a scenario (default: the thesis worst case; docs/physics.md §3.1).

    python scripts/generate_drogue_mesh.py [--scenario NAME] [--set PATH=VALUE ...] [--out FILE]
"""

import argparse
import sys
from pathlib import Path

from docksim_drake.report.drogue_mesh import DROGUE_OBJ, write_drogue_obj
from docksim_drake.model.scenario import DEFAULT_SCENARIO_FILE, DEFAULT_SCENARIO_NAME, ScenarioError, drogue_profile, load_scenario


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenario-file", type=Path, default=DEFAULT_SCENARIO_FILE)
    parser.add_argument("--scenario", default=DEFAULT_SCENARIO_NAME)
    parser.add_argument("--set", dest="overrides", action="extend", nargs="+", default=[], metavar="PATH=VALUE")
    parser.add_argument("--out", type=Path, default=DROGUE_OBJ, help=f"default: {DROGUE_OBJ}")
    args = parser.parse_args(argv)
    try:
        scenario = load_scenario(args.scenario_file, args.scenario, args.overrides)
    except ScenarioError as e:
        print(f"generate_drogue_mesh: error: {e}", file=sys.stderr)
        return 2
    print(write_drogue_obj(drogue_profile(scenario), args.out))
    return 0


if __name__ == "__main__":
    sys.exit(main())
