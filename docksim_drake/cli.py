"""The `docksim` command line (SPEC §8).

Every bad input ends in one line on stderr naming the field, exit code 2, and no
run folder.  A run interrupted with Ctrl-C keeps what it simulated (status
`interrupted`, exit code 130); a diverged run keeps it too (exit code 1).
"""

import argparse
import json
import statistics
import sys
from datetime import datetime, timezone
from pathlib import Path

from docksim_drake.scenario import (
    DEFAULT_SCENARIO_FILE,
    DEFAULT_SCENARIO_NAME,
    ScenarioError,
    load_scenario,
)


class UsageError(Exception):
    """A bad command-line argument; the message names it."""


def _add_scenario_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--scenario-file",
        type=Path,
        default=DEFAULT_SCENARIO_FILE,
        help="YAML file of named scenarios (default: diagrams/numerical.yaml)",
    )
    p.add_argument("--scenario", default=DEFAULT_SCENARIO_NAME, help=f"scenario name (default: {DEFAULT_SCENARIO_NAME})")
    p.add_argument(
        "--set",
        dest="overrides",
        metavar="PATH=VALUE",
        action="extend",
        nargs="+",
        default=[],
        help="override a scenario field, e.g. --set contact.damping=none simulator_config.accuracy=1e-7",
    )


def _default_out(scenario_name: str) -> Path:
    stamp = datetime.now(timezone.utc).strftime("%Y%m%dT%H%M%SZ")
    return Path("runs") / f"{scenario_name}-{stamp}"


def _check_out_dir(out: Path) -> None:
    if out.exists() and not out.is_dir():
        raise UsageError(f"--out: {out} exists and is not a folder")


def cmd_numerical(args) -> int:
    from docksim_drake.numerical_run import result_table, simulate, write_run

    scenario = load_scenario(args.scenario_file, args.scenario, args.overrides)
    out = args.out or _default_out(args.scenario)
    _check_out_dir(out)
    print(f"docksim numerical: {args.scenario} from {args.scenario_file}", file=sys.stderr)
    meshcat = None
    # [visualization hook: issue 5 — start Meshcat for --meshcat / the recording]
    run = simulate(scenario, args.scenario, progress=not args.no_progress, meshcat=meshcat)
    summary = write_run(run, out)
    # [visualization hook: issue 5 — write recording.html and preview.png]
    # [report hook: issue 4 — write plots/, report.html, requirements.json unless --no-report]
    print(f"{args.scenario}: {run.status}" + (f" ({run.message})" if run.message else ""))
    print(result_table(summary))
    print(f"results in {out}/ (summary.json, timeseries.npz, timeseries.csv, scenario.yaml)")
    if run.status == "interrupted":
        return 130
    return 1 if run.status == "diverged" else 0


def cmd_bench(args) -> int:
    from docksim_drake.numerical_run import simulate, summarize

    scenario = load_scenario(args.scenario_file, args.scenario, args.overrides)
    if args.repeat < 1:
        raise UsageError("--repeat: must be at least 1")
    walls, summary = [], None
    for i in range(args.repeat):
        run = simulate(scenario, args.scenario)
        summary = summarize(run)
        walls.append(run.wall_time_s)
        print(
            f"  run {i + 1}/{args.repeat}: {summary['status']}, {summary['sim_time_s']:.3f} s simulated in "
            f"{run.wall_time_s:.3f} s ({summary['realtime_factor']:.1f}× real time, {summary['steps']} steps)",
            file=sys.stderr,
        )
    result = {
        "scenario": args.scenario,
        "repeat": args.repeat,
        "status": summary["status"],
        "sim_time_s": summary["sim_time_s"],
        "steps": summary["steps"],
        "wall_time_s": {"min": min(walls), "median": statistics.median(walls), "max": max(walls)},
        "realtime_factor": {"best": summary["sim_time_s"] / min(walls), "median": summary["sim_time_s"] / statistics.median(walls)},
    }
    print(json.dumps(result, indent=2))
    if args.out:
        from docksim_drake.outputs import write_json

        args.out.parent.mkdir(parents=True, exist_ok=True)
        write_json(args.out, result)
    return 0


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="docksim", description="Probe-and-drogue docking of two free-floating spacecraft, simulated with Drake."
    )
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")

    p = sub.add_parser("numerical", help="run a scenario through the numerical docking diagram")
    _add_scenario_arguments(p)
    p.add_argument("--out", type=Path, help="run folder (default: runs/<scenario>-<UTC timestamp>/)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    # [numerical options hook: issues 4 and 5 add --no-report, --meshcat here]
    p.set_defaults(func=cmd_numerical)

    # [verify subcommand hook: issue 3]

    # [report subcommand hook: issue 4]

    # [view subcommand hook: issue 5]

    p = sub.add_parser("bench", help="time a scenario (default: the thesis worst case) over repeated runs")
    _add_scenario_arguments(p)
    p.add_argument("--repeat", type=int, default=5, help="number of runs (default: 5)")
    p.add_argument("--out", type=Path, help="also write the result as JSON to this file")
    p.set_defaults(func=cmd_bench)
    return parser


def main(argv=None) -> int:
    args = build_parser().parse_args(argv)
    try:
        return args.func(args)
    except (ScenarioError, UsageError) as e:
        print(f"docksim: error: {e}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
