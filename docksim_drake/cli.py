"""The `docksim` command line (README, "Running a scenario" and "Outputs").

Every bad input ends in one line on stderr naming the field, exit code 2, and no
run folder.  A run interrupted with Ctrl-C keeps what it simulated (status
`interrupted`, exit code 130); a diverged run keeps it too (exit code 1).
"""

import argparse
import json
import statistics
import sys
import time
from datetime import datetime, timezone
from pathlib import Path

from docksim_drake.requirements import (
    DEFAULT_ACCURACY_FRACTION,
    DEFAULT_RIG_FILE,
    DEFAULT_SAFETY_FACTOR,
    DEFAULT_SAMPLES_PER_CONTACT,
)
from docksim_drake.scenario import (
    DEFAULT_SCENARIO_FILE,
    DEFAULT_SCENARIO_NAME,
    ScenarioError,
    load_scenario,
    parse_set,
)


# The exit code of a HIL run that an interlock stopped (README, "Running a scenario").
EXIT_INTERLOCK = 4


class UsageError(Exception):
    """A bad command-line argument; the message names it."""


def _add_scenario_arguments(p: argparse.ArgumentParser, file=DEFAULT_SCENARIO_FILE, name=DEFAULT_SCENARIO_NAME) -> None:
    p.add_argument(
        "--scenario-file",
        type=Path,
        default=file,
        help=f"YAML file of named scenarios (default: diagrams/{Path(file).name})",
    )
    p.add_argument("--scenario", default=name, help=f"scenario name (default: {name})")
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


def _load(args, schema=None):
    """The scenario the arguments name, with its `--set` overrides."""
    return load_scenario(args.scenario_file, args.scenario, [parse_set(item) for item in args.overrides], schema=schema)


def _wait_for_browser(meshcat) -> None:
    """--meshcat: print the URL and wait until a browser connects (Ctrl-C cancels)."""
    print(f"Meshcat: {meshcat.web_url()} (localhost only); the run starts when a browser connects (Ctrl-C cancels)", file=sys.stderr, flush=True)
    while meshcat.GetNumActiveConnections() < 1:
        time.sleep(0.1)


def _start_meshcat(live: bool):
    """A Meshcat for the run's recording (and the live view), or None with a message."""
    from docksim_drake.visualization import StartLocalMeshcat

    try:
        return StartLocalMeshcat(quiet=not live)
    except RuntimeError as e:
        print(f"docksim: no recording.html: cannot start Meshcat: {str(e).splitlines()[0]}", file=sys.stderr)
        return None


def cmd_numerical(args) -> int:
    from docksim_drake.numerical_run import result_table, write_run
    from docksim_drake.progress import SimProgress
    from docksim_drake.runner import DockingSim

    scenario = _load(args)
    out = args.out or _default_out(args.scenario)
    _check_out_dir(out)
    print(f"docksim numerical: {args.scenario} from {args.scenario_file}", file=sys.stderr)
    meshcat = _start_meshcat(args.meshcat)
    sim = DockingSim(scenario)
    sim.reset(scenario, args.scenario)
    hooks = []
    if args.meshcat and meshcat is not None:
        from docksim_drake.visualization import LiveView, run_cameras

        _wait_for_browser(meshcat)
        hooks.append(LiveView(meshcat, scenario, sim.diagram, run_cameras(scenario)))
        if scenario.simulator_config.target_realtime_rate <= 0.0:
            sim.simulator.set_target_realtime_rate(1.0)  # Pacing only: the steps are the same.
    with SimProgress(scenario.duration, enabled=not args.no_progress) as progress:
        hooks.append(progress)
        run = sim.run(hooks)
        progress.close(run.t_step[-1] if len(run.t_step) else None)
    summary = write_run(run, out)
    if meshcat is not None:
        from docksim_drake.visualization import write_run_visualization

        print(write_run_visualization(meshcat, run, summary, out, preview=not args.no_preview), file=sys.stderr)
        if args.meshcat:
            print(f"Meshcat: the recording is loaded at {meshcat.web_url()}; it stays playable in that tab after exit", file=sys.stderr)
    if not args.no_report:
        from docksim_drake.report import ReportError, make_report, verdict_line

        try:  # The thesis Table 5.1 rig and the default options; the run's exit code stays the run's.
            report = make_report(out)
            print(
                f"report in {report.html} (plots/, requirements.json; {report.wall_time_s:.1f} s); "
                + verdict_line(report.requirements),
                file=sys.stderr,
            )
        except (ReportError, ScenarioError) as e:
            print(f"docksim numerical: no report: {e}", file=sys.stderr)
    print(f"{args.scenario}: {run.status}" + (f" ({run.message})" if run.message else ""))
    print(result_table(summary))
    print(f"results in {out}/ (summary.json, timeseries.npz, timeseries.csv, scenario.yaml, recording.html, preview.png"
          + (")" if args.no_report else ", report.html, requirements.json, plots/)"))
    if run.status == "interrupted":
        return 130
    return 1 if run.status == "diverged" else 0


def cmd_bench(args) -> int:
    from docksim_drake.numerical_run import summarize
    from docksim_drake.runner import DockingSim

    scenario = _load(args)
    if args.repeat < 1:
        raise UsageError("--repeat: must be at least 1")
    walls, summary = [], None
    sim = DockingSim(scenario)  # Built once; every repeat resets it.
    for i in range(args.repeat):
        sim.reset(scenario, args.scenario)
        run = sim.run()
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
        "docking_time_s": summary["docking_time_s"],
        "wall_time_s": {"min": min(walls), "median": statistics.median(walls), "max": max(walls)},
        "realtime_factor": {"best": summary["sim_time_s"] / min(walls), "median": summary["sim_time_s"] / statistics.median(walls)},
    }
    print(json.dumps(result, indent=2))
    if args.out:
        from docksim_drake.outputs import write_json

        args.out.parent.mkdir(parents=True, exist_ok=True)
        write_json(args.out, result)
    return 0


def cmd_hil(args) -> int:
    from docksim_drake.hil_run import (
        HilSim,
        reference_from_folder,
        reference_from_run,
        reference_platform_path,
        write_hil_run,
    )
    from docksim_drake.hil_scenario import HilScenario, numerical_part, stewart_geometry
    from docksim_drake.numerical_run import result_table
    from docksim_drake.progress import SimProgress
    from docksim_drake.runner import simulate
    from docksim_drake.stewart import check_path

    scenario = _load(args, schema=HilScenario)
    out = args.out or _default_out(args.scenario)
    _check_out_dir(out)
    print(f"docksim hil: {args.scenario} from {args.scenario_file}", file=sys.stderr)
    if args.reference is not None:
        try:
            reference = reference_from_folder(args.reference)
        except ValueError as e:
            raise UsageError(f"--reference: {e}") from None
        print(f"docksim hil: the numerical reference from {args.reference}", file=sys.stderr)
    else:
        reference_run = simulate(numerical_part(scenario), args.scenario)
        reference = reference_from_run(reference_run)
        print(f"docksim hil: numerical reference {reference.summary['status']} in {reference_run.wall_time_s:.2f} s", file=sys.stderr)
    # The path the rig will be commanded along, checked against the hexapod's workspace first.
    path, times = reference_platform_path(scenario, reference.samples)
    check = check_path(stewart_geometry(scenario), path, scenario.rig.hexapod.stroke, times=times)
    if not check.ok:
        raise ScenarioError("rig.hexapod.stroke", f"the reference path leaves the hexapod's workspace: {check.message}")
    sim = HilSim(scenario)
    sim.reset(scenario, args.scenario)
    status = (lambda: sim.lateness.status() if sim.lateness is not None else "") if args.realtime else None
    with SimProgress(scenario.duration, label="HIL" + (" real time" if args.realtime else ""), enabled=not args.no_progress, status=status) as progress:
        hil = sim.run([progress], realtime_rate=1.0 if args.realtime else 0.0)
        progress.close(hil.run.t_step[-1] if len(hil.run.t_step) else None)
    summary, comparison = write_hil_run(hil, reference, out)
    if not args.no_recording:
        meshcat = _start_meshcat(False)
        if meshcat is not None:
            from docksim_drake.rig_visualization import write_hil_visualization

            print(write_hil_visualization(meshcat, hil, summary, out, preview=not args.no_preview), file=sys.stderr)
    if not args.no_report:
        from docksim_drake.report import make_report, verdict_line

        try:
            report = make_report(out)
            print(f"report in {report.html} ({report.wall_time_s:.1f} s); " + verdict_line(report.requirements), file=sys.stderr)
        except (ScenarioError, ValueError) as e:
            print(f"docksim hil: no report: {e}", file=sys.stderr)
    print(f"{args.scenario}: {hil.status}" + (f" ({hil.run.message})" if hil.run.message else ""))
    print(result_table(summary))
    print(hil_table(summary, comparison))
    print(f"results in {out}/ (summary.json, comparison.json, timeseries.npz, timeseries.csv, scenario.yaml"
          + ("" if args.no_recording else ", recording.html") + ("" if args.no_report else ", report.html, plots/") + ")")
    if hil.status == "interrupted":
        return 130
    if hil.status == "interlock":
        return EXIT_INTERLOCK
    return 1 if hil.status == "diverged" else 0


def hil_table(summary: dict, comparison: dict) -> str:
    """The HIL block of the result table, and the comparison's verdict."""
    h, d = summary["hil"], comparison["deltas"]

    def rel(delta):
        return "—" if delta["relative"] is None else f"{delta['relative'] * 100:+.2f} %"

    def restitution(values):
        return ", ".join("—" if v is None else f"{v:.3f}" for v in values) or "—"

    rows = [
        ("rig", f"{h['rig']} at {h['rate_hz']:g} Hz"),
        ("interlock", "—" if h["interlock"] is None else f"{h['interlock']['reason']} at {h['interlock']['time_s']:.4f} s "
                                                           f"({h['interlock']['value']:.6g}, limit {h['interlock']['limit']:.6g})"),
        ("tracking error rms / max", f"{h['tracking_error_m']['rms'] * 1e3:.4f} mm / {h['tracking_error_m']['max'] * 1e3:.4f} mm"),
        ("FK iterations max / mean", f"{h['fk_iterations']['max']} / {h['fk_iterations']['mean']:.2f}"),
        ("restitution HIL", restitution(h["restitution"]["hil"])),
        ("restitution reference", restitution(h["restitution"]["reference"])),
        ("loop energy final / max", f"{h['loop_energy_J']['final']:.4g} J / {h['loop_energy_J']['max']:.4g} J"),
        ("compensation", h["compensation"]["mode"]),
        ("contact point error median / p95", "—" if h["contact_point_error_m"] is None else
         f"{h['contact_point_error_m']['median'] * 1e3:.4f} mm / {h['contact_point_error_m']['p95'] * 1e3:.4f} mm"),
        ("faults", ", ".join(f"{f['kind']} (" + ("caught: " + f["caught"]["reason"] if f["caught"] else "not caught") + ")"
                             for f in h["faults"]) or "—"),
        ("lateness p50 / p99 / max, overruns", "—" if h["timing"] is None else
         f"{h['timing']['p50_us']:.0f} / {h['timing']['p99_us']:.0f} / {h['timing']['max_us']:.0f} µs, "
         f"{h['timing']['overruns']} of {h['timing']['steps']} steps"),
        ("vs reference: docking time", rel(d["docking_time_s"])),
        ("vs reference: chaser axial / shear", f"{rel(d['peak_force_N']['chaser']['axial'])} / {rel(d['peak_force_N']['chaser']['shear'])}"),
        ("vs reference: tip rms / max", f"{d['probe_tip_in_drogue_m']['rms'] * 1e3:.4f} mm / {d['probe_tip_in_drogue_m']['max'] * 1e3:.4f} mm"),
        ("comparison", "PASSED" if comparison["passed"] else "FAILED: " + ", ".join(k for k, v in comparison["checks"].items() if not v)),
    ]
    width = max(len(k) for k, _ in rows)
    return "\n".join(f"  {k:<{width}}  {v}" for k, v in rows)


def cmd_verify(args) -> int:
    from docksim_drake.verification import run_verification, summary_table

    out = args.out or _default_out("verification")
    _check_out_dir(out)
    mode = "quick suite" if args.quick else "full suite"
    print(f"docksim verify: {mode}, results into {out}/", file=sys.stderr)
    try:
        report = run_verification(out, quick=args.quick, log=lambda line: print(line, file=sys.stderr))
    except KeyboardInterrupt:
        print("docksim verify: interrupted; nothing written", file=sys.stderr)
        return 130
    print(f"verification {'PASSED' if report['passed'] else 'FAILED'} ({report['wall_time_s']:.1f} s)")
    print(summary_table(report))
    print(f"results in {out}/ (verification.json, verification.html, plots/)")
    return 0 if report["passed"] else 1


def cmd_sweep(args) -> int:
    from docksim_drake.sweep import SweepError, load_sweep_spec, run_sweep
    from docksim_drake.sweep_report import make_sweep_report, report_table

    if args.workers is not None and args.workers < 1:
        raise UsageError(f"--workers: must be at least 1, got {args.workers}")
    spec, _, base_text = load_sweep_spec(args.spec, model=args.model)
    out = args.out or (args.db.parent if args.db else _default_out(spec.name))
    _check_out_dir(out)
    db = args.db or out / "sweep.sqlite"
    if db.exists() and not db.is_file():
        raise UsageError(f"--db: {db} exists and is not a file")
    print(f"docksim sweep: {spec.name} ({spec.model} model, base {spec.base_name}), database {db}", file=sys.stderr)
    try:
        result = run_sweep(spec, db, base_text=base_text, workers=args.workers, scheduler=args.dask_scheduler,
                           progress=not args.no_progress, log=lambda line: print(line, file=sys.stderr))
    except SweepError as e:
        raise UsageError(str(e)) from None
    print(f"{spec.name}: {result.status}: {result.cases_run} cases run now ({result.failures} failed or invalid) in "
          f"{result.wall_time_s:.1f} s, {result.cases_per_min:.1f} cases/min on {result.executor}; {result.cases_total} in the database")
    if result.status == "interrupted":
        print(f"docksim sweep: interrupted; the finished cases are in {db}; run again with --db {db} to finish", file=sys.stderr)
        return 130
    if result.status == "failed":
        print(f"docksim sweep: {result.message}", file=sys.stderr)
        return 1
    report = make_sweep_report(db, out)
    print(report_table(report.summary))
    print(f"results in {out}/ ({db.name}, report.html, sweep_summary.json, plots/"
          + (", worst_docked_case.yaml)" if report.worst_case_file else ")"))
    return 0


def cmd_report(args) -> int:
    if args.run_dir.is_file():  # A sweep database (docksim sweep), not a run folder.
        from docksim_drake.sweep_report import make_sweep_report, report_table

        report = make_sweep_report(args.run_dir)
        print(report_table(report.summary))
        print(f"report in {report.html} (plots/, sweep_summary.json; {report.wall_time_s:.1f} s)")
        return 0
    from docksim_drake.report import ReportError, make_report, requirements_table, verdict_line

    try:
        result = make_report(
            args.run_dir,
            rig_file=args.rig,
            safety_factor=args.safety_factor,
            samples_per_contact=args.samples_per_contact,
            accuracy_fraction=args.accuracy_fraction,
        )
    except ReportError as e:
        raise UsageError(f"RUN_DIR: {e} (docksim numerical --out DIR writes a run folder)") from None
    print(requirements_table(result.requirements))
    print(verdict_line(result.requirements))
    print(
        f"report in {result.html} (plots/ with {len(result.plots)} figures, requirements.json; "
        f"{result.wall_time_s:.1f} s)"
    )
    return 0


def cmd_view(args) -> int:
    from docksim_drake.visualization import serve_run_forever

    if not (args.run_dir / "recording.html").is_file():
        raise UsageError(f"RUN_DIR: no recording.html in {args.run_dir}")
    if not 0 <= args.port <= 65535:
        raise UsageError(f"--port: must be in 0..65535, got {args.port}")
    try:
        return serve_run_forever(args.run_dir, args.port)
    except OSError as e:
        raise UsageError(f"--port: cannot serve on localhost:{args.port}: {e.strerror or e}") from None


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="docksim", description="Probe-and-drogue docking of two free-floating spacecraft, simulated with Drake."
    )
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")

    p = sub.add_parser("numerical", help="run a scenario through the numerical docking diagram")
    _add_scenario_arguments(p)
    p.add_argument("--out", type=Path, help="run folder (default: runs/<scenario>-<UTC timestamp>/)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.add_argument("--no-report", action="store_true", help="skip the report (plots/, report.html, requirements.json)")
    p.add_argument("--meshcat", action="store_true", help="show the run live in Meshcat (prints its localhost URL; waits for a browser)")
    p.add_argument("--no-preview", action="store_true", help="skip preview.png (the headless-browser screenshot of recording.html)")
    p.set_defaults(func=cmd_numerical)

    from docksim_drake.hil_scenario import DEFAULT_HIL_FILE, DEFAULT_HIL_SCENARIO

    p = sub.add_parser(
        "hil",
        help="run a scenario through the HIL rig twin and compare it with the numerical model",
        description="Simulate the hardware-in-the-loop rig (a Stewart platform carrying the probe, a force/torque "
        "reaction table carrying the drogue, closed through the spacecraft dynamics at the loop rate) and compare "
        "it with the numerical model on the same scenario.",
    )
    _add_scenario_arguments(p, DEFAULT_HIL_FILE, DEFAULT_HIL_SCENARIO)
    p.add_argument("--out", type=Path, help="run folder (default: runs/<scenario>-<UTC timestamp>/)")
    p.add_argument("--reference", type=Path, metavar="RUN_DIR", help="numerical run folder to compare with (default: run the numerical model now)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.add_argument("--no-report", action="store_true", help="skip the report (plots/, report.html, requirements.json)")
    p.add_argument("--no-recording", action="store_true", help="skip recording.html and preview.png")
    p.add_argument("--no-preview", action="store_true", help="skip preview.png")
    p.add_argument(
        "--realtime",
        action="store_true",
        help="pace the loop at wall-clock time and report each step's lateness (summary.json hil.timing)",
    )
    p.set_defaults(func=cmd_hil)

    p = sub.add_parser(
        "verify",
        help="verify the contact physics against analytic results and conservation laws",
        description="Run the verification cases of docs/physics.md §7 (Hertz impact, restitution laws, conservation, "
        "passivity, convergence, geometry, friction) through the product's own systems and write "
        "verification.json and a self-contained verification.html.  Exit code 0 when every gated row "
        "passes, 1 otherwise.",
    )
    p.add_argument("--out", type=Path, help="output folder (default: runs/verification-<UTC timestamp>/)")
    p.add_argument(
        "--quick", action="store_true", help="fewer speeds and grid points, coarser brute-force sampling (well under a minute)"
    )
    p.set_defaults(func=cmd_verify)

    p = sub.add_parser(
        "report",
        help="figures, report.html and the rig's hardware requirements of a run folder",
        description="Write plots/*.png, requirements.json and a self-contained report.html into RUN_DIR "
        "(a folder written by docksim numerical), and check the hardware requirements the run puts on "
        "the HIL rig against a rig specification.",
    )
    p.add_argument("run_dir", type=Path, metavar="RUN_DIR|DB",
                   help="run folder (summary.json, timeseries.npz, scenario.yaml), or a sweep database (docksim sweep)")
    p.add_argument(
        "--rig",
        type=Path,
        default=DEFAULT_RIG_FILE,
        metavar="FILE",
        help="rig specification YAML (default: models/rig_thesis_table_5_1.yaml, the thesis's Table 5.1)",
    )
    p.add_argument(
        "--safety-factor",
        type=float,
        default=DEFAULT_SAFETY_FACTOR,
        metavar="F",
        help=f"factor (≥ 1) on the peak contact force (default: {DEFAULT_SAFETY_FACTOR:g})",
    )
    p.add_argument(
        "--samples-per-contact",
        type=int,
        default=DEFAULT_SAMPLES_PER_CONTACT,
        metavar="N",
        help=f"loop samples needed within the shortest contact; sets the loop rate (default: {DEFAULT_SAMPLES_PER_CONTACT})",
    )
    p.add_argument(
        "--accuracy-fraction",
        type=float,
        default=DEFAULT_ACCURACY_FRACTION,
        metavar="F",
        help=f"positioning accuracy needed, as a fraction in (0, 1] of the peak penetration (default: {DEFAULT_ACCURACY_FRACTION:g})",
    )
    p.set_defaults(func=cmd_report)

    p = sub.add_parser(
        "sweep",
        help="run a grid or Monte Carlo sweep of a scenario into an SQLite file (resumable)",
        description="Run the cases of a sweep spec (diagrams/sweeps/*.yaml) in local worker processes or on a "
        "dask.distributed cluster; every finished case is a row of the SQLite database, a rerun with the same "
        "--db runs only the missing cases; then write report.html into --out.",
    )
    p.add_argument("spec", type=Path, metavar="SPEC.yaml", help="sweep spec, e.g. diagrams/sweeps/capture_envelope.yaml")
    p.add_argument("--workers", type=int, help="local worker processes (default: the core count; 1 runs in this process)")
    p.add_argument("--dask-scheduler", metavar="ADDRESS", help="run on this dask.distributed scheduler, e.g. tcp://10.0.0.5:8786")
    p.add_argument("--db", type=Path, metavar="FILE", help="SQLite database (default: OUT/sweep.sqlite); an existing one is resumed")
    p.add_argument("--out", type=Path, help="results folder (default: the database's folder, else runs/<spec>-<UTC timestamp>/)")
    p.add_argument("--model", help="model to run (default: the spec's model, else numerical)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.set_defaults(func=cmd_sweep)

    p = sub.add_parser("view", help="serve a run folder's recording.html on localhost (Ctrl-C ends)")
    p.add_argument("run_dir", type=Path, metavar="RUN_DIR", help="run folder written by docksim numerical")
    p.add_argument("--port", type=int, default=0, help="port on localhost (default: any free port)")
    p.set_defaults(func=cmd_view)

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
    except KeyboardInterrupt:  # Outside a simulation (which keeps its results itself).
        print("docksim: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
