#!/usr/bin/env python3
"""Renders the Drake diagrams to diagrams/<name>.dot and diagrams/<name>.svg from the
builders' GetGraphvizString() (Graphviz's `dot` draws the SVG).

    python scripts/render_diagrams.py            # all of docksim_drake.report.diagram_render.DIAGRAMS
    python scripts/render_diagrams.py numerical  # one
    python scripts/render_diagrams.py --check    # exit 1 if a checked-in .dot is stale

A later diagram reuses this: add its builder to DIAGRAMS, or call
`render_diagram(diagram, name)` on any builder's Diagram.
"""

import argparse
import sys

from docksim_drake.report.diagram_render import DIAGRAMS, DIAGRAMS_DIR, deterministic_dot, render_diagram


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("names", nargs="*", metavar="NAME", help=f"diagrams to render (default: all: {', '.join(DIAGRAMS)})")
    parser.add_argument("--check", action="store_true", help="only compare the checked-in .dot files with the code")
    parser.add_argument("--no-svg", action="store_true", help="write the .dot only")
    args = parser.parse_args(argv)
    unknown = [n for n in args.names if n not in DIAGRAMS]
    if unknown:
        print(f"render_diagrams: error: unknown diagram {unknown[0]!r}; choose from {', '.join(DIAGRAMS)}", file=sys.stderr)
        return 2
    stale = []
    for name in args.names or list(DIAGRAMS):
        diagram = DIAGRAMS[name]()
        if args.check:
            path = DIAGRAMS_DIR / f"{name}.dot"
            if not path.is_file() or path.read_text() != deterministic_dot(diagram):
                stale.append(path)
            continue
        try:
            for path in render_diagram(diagram, name, svg=not args.no_svg):
                print(path)
        except RuntimeError as e:
            print(f"render_diagrams: error: {e}", file=sys.stderr)
            return 2
    if stale:
        print("stale: " + ", ".join(str(p) for p in stale) + " (run scripts/render_diagrams.py)", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
