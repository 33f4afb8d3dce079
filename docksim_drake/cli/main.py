"""The `docksim` command line (README, "Running a scenario" and "When things go wrong").

Every bad input or unusable output location ends in one line on stderr naming the
field or option, exit code 2, and nothing written.  A run that diverges keeps what it
simulated (exit code 1); so does a HIL run stopped by an interlock (exit code 4).  SIGINT and SIGTERM are handled alike at every phase
(docksim_drake.core.signals): the first one stops the simulation, the outputs are written
with further signals deferred, and the exit code is 130 (143 for SIGTERM).  Anything
unexpected is one line too, exit code 3, with `--debug` for the traceback.

This module imports nothing heavy at load time, so that the signal handlers are in
place before pydrake is imported.  A command is a `cmd_*` function built from the
shared helpers below (`load_from_args`, `claim_run_folder`, `write_outputs`,
`run_exit_code`, `add_subcommand`), which a new command reuses as they are.
"""

import argparse
import os
import sys
import time
from pathlib import Path

from docksim_drake.core import signals
from docksim_drake.core.errors import UserError

EXIT_OK, EXIT_FAILED, EXIT_USAGE, EXIT_INTERNAL, EXIT_INTERLOCK = 0, 1, 2, 3, 4
MAX_BENCH_REPEAT = 1000  # docksim bench --repeat.
NUMERICAL_PRODUCTS = ("summary.json", "scenario.yaml", "timeseries.npz", "timeseries.csv", "recording.html", "preview.png",
                      "report.html", "requirements.json", "plots")
HIL_PRODUCTS = ("summary.json", "comparison.json", "scenario.yaml", "timeseries.npz", "timeseries.csv", "recording.html",
                "preview.png", "report.html", "requirements.json", "plots")
VERIFY_PRODUCTS = ("verification.json", "verification.html", "plots")


class UsageError(UserError):
    """A bad command-line argument; the message names it."""


# The flag (or argument) that gives each role a library error may name (core.errors
# ROLES): the one place the library's roles become the command line's words
# (docs/architecture.md §7).
ROLE_FLAGS = {
    "scenario file": "--scenario-file",
    "scenario name": "--scenario",
    "override": "--set",
    "rig file": "--rig",
    "safety factor": "--safety-factor",
    "samples per contact": "--samples-per-contact",
    "accuracy fraction": "--accuracy-fraction",
    "workers": "--workers",
    "dask scheduler": "--dask-scheduler",
    "database": "--db",
    "output folder": "--out",
    "output file": "--out",
    "run folder": "RUN_DIR",
    "reference": "--reference",
    "force": "--force",
}


def flag_text(e: BaseException) -> str:
    """An error's message with the roles it names called by their flags (ROLE_FLAGS)."""
    return e.text(ROLE_FLAGS) if isinstance(e, UserError) else str(e)


class _Parser(argparse.ArgumentParser):
    """argparse, with its errors as one line (a UsageError) instead of usage + exit."""

    def error(self, message):
        raise UsageError(f"{message} (see {self.prog} --help)")


def path_argument(text: str) -> Path:
    """An argparse type: a path that is not empty (Path("") would be the current
    folder) and holds no NUL."""
    if not text.strip():
        raise argparse.ArgumentTypeError("is empty; give a folder or file name")
    if "\x00" in text:
        raise argparse.ArgumentTypeError("contains a NUL character")
    from docksim_drake.run.run_folder import path_length_problem

    problem = path_length_problem(text)
    if problem:
        raise argparse.ArgumentTypeError(problem)
    return Path(text)


def add_subcommand(sub, name: str, **kwargs) -> argparse.ArgumentParser:
    """A subcommand's parser, with the options every command takes (--debug)."""
    p = sub.add_parser(name, **kwargs)
    p.add_argument("--debug", action="store_true", default=argparse.SUPPRESS, help="show the traceback of an unexpected error")
    return p


def _add_scenario_arguments(p: argparse.ArgumentParser, default_file: Path = None, default_name: str = "ThesisWorstCase") -> None:
    p.add_argument(
        "--scenario-file",
        type=path_argument,
        default=default_file,
        help=f"YAML file of named scenarios (default: {default_file.name if default_file else 'diagrams/numerical.yaml'})",
    )
    p.add_argument("--scenario", default=default_name, help=f"scenario name (default: {default_name})")
    p.add_argument(
        "--set",
        dest="overrides",
        metavar="PATH=VALUE",
        action="extend",
        nargs="+",
        default=[],
        help="override a scenario field, e.g. --set contact.damping=none simulator_config.accuracy=1e-7",
    )


def _add_out_arguments(p: argparse.ArgumentParser, help_text: str) -> None:
    p.add_argument("--out", type=path_argument, help=help_text)
    p.add_argument("--force", action="store_true", help="replace the run already in --out (its files are removed first)")


# ---------------------------------------------------------------------------
# Shared helpers of the commands.


def _stderr(*parts) -> None:
    print(*parts, file=sys.stderr, flush=True)


class _FirstRunCompile:
    """A first run (README, "Performance"): when numba starts compiling docksim's
    functions (those not in the cache yet, jit.cold_kernels), says so, with the estimate
    of jit.compile_estimate_s, and at `end` how long the compile took (kept for the next
    estimate).  The runners leave that time out of the real-time factor.  Also a context
    manager (`end` only when the block succeeds)."""

    def __init__(self, command: str):
        self.command = command
        self.clock = None
        self._cold: list = []

    def _announce(self) -> None:
        from docksim_drake.core.jit import cold_kernels, compile_estimate_s

        self._cold = cold_kernels()
        if not self._cold:
            return
        line = (f"docksim {self.command}: compiling kernels, once per install (≈ {compile_estimate_s(len(self._cold)):.0f} s; "
                "not counted in the real-time factor)")
        try:
            from tqdm import tqdm

            tqdm.write(line, file=sys.stderr)  # Above a progress bar, if one is shown.
        except ImportError:
            _stderr(line)

    def begin(self) -> "_FirstRunCompile":
        from docksim_drake.core.jit import CompileClock

        self.clock = CompileClock(on_start=self._announce).__enter__()
        return self

    def end(self) -> None:
        from docksim_drake.core.jit import cold_kernels, record_compile

        if self.clock is None:
            return
        self.clock.__exit__(None, None, None)
        if self._cold and self.clock.compiles:
            compiled = len(self._cold) - len(cold_kernels())
            record_compile(self.clock.seconds, compiled)
            _stderr(f"docksim {self.command}: {compiled} kernels compiled in {self.clock.seconds:.1f} s")
        self.clock = None

    def __enter__(self) -> "_FirstRunCompile":
        return self.begin()

    def __exit__(self, kind, *exc) -> None:
        if kind is None:
            self.end()
        elif self.clock is not None:
            self.clock.__exit__(None, None, None)
            self.clock = None


def _stdout(*parts) -> None:
    """print() to stdout that survives a closed pipe (`docksim ... | head`)."""
    try:
        print(*parts, flush=True)
    except BrokenPipeError:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())


def load_from_args(args, schema=None):
    """The scenario the arguments name (--scenario-file, --scenario), with its --set
    overrides, loaded with `schema` (default NumericalScenario).  Raises ScenarioError."""
    from docksim_drake.model.scenario import DEFAULT_SCENARIO_FILE, load_scenario, parse_set

    overrides = [parse_set(item) for item in args.overrides]
    return load_scenario(args.scenario_file or DEFAULT_SCENARIO_FILE, args.scenario, overrides, schema=schema)


def out_folder(args, name: str) -> Path:
    """--out, or runs/<name>-<UTC stamp> with the name sanitised; checked at once
    (an unusable location is an OutputError before any work)."""
    from docksim_drake.run.run_folder import check_folder, default_run_folder

    out = args.out if args.out is not None else default_run_folder(name)
    return check_folder(out, "output folder")


def claim_run_folder(out: Path, scenario, products, force: bool):
    """The RunFolder for a run of `scenario` into `out`: free space and the file-size
    limit checked against what the run may write, locked, an earlier run refused
    unless `force`.  Use it as a context manager."""
    from docksim_drake.run.run_folder import RunFolder
    from docksim_drake.model.scenario import estimated_output_bytes

    needed, largest = estimated_output_bytes(scenario)
    return RunFolder(out, role="output folder", products=products, force=force, needed_bytes=needed, largest_file_bytes=largest)


def write_outputs(out: Path, write, *args):
    """Calls `write(*args)` with signals deferred; an OSError (disk full, file too
    large, permissions changed) becomes an OutputError saying what was kept."""
    from docksim_drake.run.run_folder import LOCK_NAME, OutputError

    with signals.deferred():
        try:
            return write(*args)
        except OSError as e:
            kept = sorted(p.name for p in Path(out).iterdir() if p.name != LOCK_NAME and not p.name.startswith("."))
            raise OutputError(
                "output folder", f"cannot write in {out}: {e.strerror or e}" + (f" (kept: {', '.join(kept)})" if kept else " (nothing kept)")
            ) from None


def run_exit_code(status: str) -> int:
    """The exit code of a run that ended with `status` (a signal overrides it)."""
    code = {"interrupted": 130, "diverged": EXIT_FAILED, "interlock": EXIT_INTERLOCK}.get(status, EXIT_OK)
    return signals.exit_code(code)


def _wait_for_browser(meshcat) -> None:
    """--meshcat: print the URL and wait until a browser connects (Ctrl-C cancels)."""
    _stderr(f"Meshcat: {meshcat.web_url()} (localhost only); the run starts when a browser connects (Ctrl-C cancels)")
    while meshcat.GetNumActiveConnections() < 1:
        time.sleep(0.1)


def _start_meshcat(live: bool):
    """A Meshcat for the run's recording (and the live view), or None with a message."""
    from docksim_drake.report.visualization import StartLocalMeshcat

    try:
        return StartLocalMeshcat(quiet=not live)
    except RuntimeError as e:
        _stderr(f"docksim: no recording.html: cannot start Meshcat: {str(e).splitlines()[0]}")
        return None


# ---------------------------------------------------------------------------
# The commands.


def cmd_numerical(args) -> int:
    out = out_folder(args, args.scenario)
    scenario = load_from_args(args)
    with claim_run_folder(out, scenario, NUMERICAL_PRODUCTS, args.force):
        try:
            run, meshcat = _simulate(args, scenario)
        except KeyboardInterrupt:
            _stderr(f"docksim numerical: interrupted ({signals.received_name() or 'KeyboardInterrupt'}) before the run; nothing written")
            return signals.exit_code(130)
        from docksim_drake.run.numerical_run import result_table, write_run

        summary = write_outputs(out, write_run, run, out)
        try:
            if signals.received() is None:
                _run_extras(args, meshcat, run, summary, out)
        except KeyboardInterrupt:
            _stderr("docksim numerical: interrupted: recording.html, preview.png and the report skipped")
    with signals.deferred():
        present = set(os.listdir(out))
        written = [name + ("/" if name == "plots" else "") for name in NUMERICAL_PRODUCTS if name in present]
        if signals.received() is not None:
            _stderr(
                f"docksim numerical: {signals.received_name()}: stopped; the run is saved in {out}/ ({', '.join(written)})"
                + ("" if "report.html" in present else f"; docksim report {out} makes the report")
            )
        _stdout(f"{args.scenario}: {run.status}" + (f" ({run.message})" if run.message else ""))
        _stdout(result_table(summary))
        _stdout(f"results in {out}/ ({', '.join(written)})")
    return run_exit_code(run.status)


def _simulate(args, scenario):
    """Builds the diagram and runs the scenario (a signal during the run ends it
    `interrupted`; one before it raises KeyboardInterrupt).  Returns (run, meshcat)."""
    from docksim_drake.core.progress import SimProgress
    from docksim_drake.run.runner import DockingSim

    _stderr(f"docksim numerical: {args.scenario} from {args.scenario_file or 'diagrams/numerical.yaml'}")
    meshcat = _start_meshcat(args.meshcat)
    sim = DockingSim(scenario)
    sim.reset(scenario, args.scenario)
    hooks = []
    if args.meshcat and meshcat is not None:
        from docksim_drake.report.visualization import LiveView, run_cameras

        _wait_for_browser(meshcat)
        hooks.append(LiveView(meshcat, scenario, sim.diagram, run_cameras(scenario)))
        if scenario.simulator_config.target_realtime_rate <= 0.0:
            sim.simulator.set_target_realtime_rate(1.0)  # Pacing only: the steps are the same.
    with _FirstRunCompile("numerical"), SimProgress(scenario.duration, enabled=not args.no_progress) as progress:
        hooks.append(progress)
        run = sim.run(hooks)
        with signals.deferred():
            progress.close(run.t_step[-1] if len(run.t_step) else None)
    return run, meshcat


def _run_extras(args, meshcat, run, summary, out: Path) -> None:
    """recording.html, preview.png and the report; a signal stops them (each file is
    written whole or not at all, the report's files all together)."""
    if meshcat is not None:
        try:
            from docksim_drake.report.visualization import write_run_visualization

            _stderr(write_run_visualization(meshcat, run, summary, out, preview=not args.no_preview)
                    + ("; preview.png skipped: --no-preview" if args.no_preview else ""))
            if args.meshcat:
                _stderr(f"Meshcat: the recording is loaded at {meshcat.web_url()}; it stays playable in that tab after exit")
        except KeyboardInterrupt:
            _stderr("docksim numerical: recording.html and preview.png skipped: interrupted")
    if args.no_report:
        return
    if signals.received() is not None:
        _stderr("docksim numerical: no report: interrupted")
        return
    try:  # The thesis Table 5.1 rig and the default options; the run's exit code stays the run's.
        from docksim_drake.report.run_report import make_report, verdict_line

        report = make_report(out)
        _stderr(f"report in {report.html} (plots/, requirements.json; {report.wall_time_s:.1f} s); " + verdict_line(report.requirements))
    except KeyboardInterrupt:
        _stderr("docksim numerical: no report: interrupted")
    except UserError as e:
        _stderr(f"docksim numerical: no report: {e}")


def cmd_bench(args) -> int:
    from docksim_drake.cli.bench import DIAGRAMS, bench_table, print_progress, run_bench
    from docksim_drake.core.outputs import write_json
    from docksim_drake.run.run_folder import check_file
    from docksim_drake.model.scenario import parse_set

    if not 1 <= args.repeat <= MAX_BENCH_REPEAT:
        raise UsageError(f"--repeat: must be at least 1 and at most {MAX_BENCH_REPEAT}, got {args.repeat}")
    check_file(args.out, "output file")
    load_from_args(args)  # A bad numerical scenario is refused before anything runs.
    diagrams = DIAGRAMS if args.diagram == "all" else (args.diagram,)
    try:
        result = run_bench(
            diagrams,
            args.repeat,
            scenario_file=args.scenario_file,
            scenario_name=args.scenario,
            overrides=[parse_set(item) for item in args.overrides],
            log=print_progress,
        )
    except KeyboardInterrupt:
        result = None
    if result is None or signals.received() is not None:
        _stderr(f"docksim bench: interrupted ({signals.received_name()}); no result")
        return signals.exit_code(130)
    _stdout(bench_table(result))

    def write():
        args.out.parent.mkdir(parents=True, exist_ok=True)
        write_json(args.out, result)

    write_outputs(args.out.parent, write)
    _stdout(f"results in {args.out}")
    return signals.exit_code(EXIT_OK)


def cmd_hil(args) -> int:
    from docksim_drake.core.progress import SimProgress
    from docksim_drake.model.hil_scenario import HilScenario
    from docksim_drake.run.hil_results import write_hil_run
    from docksim_drake.run.reference import load_reference as reference_from_folder
    from docksim_drake.run.hil_session import HilSession
    from docksim_drake.run.numerical_run import result_table

    out = out_folder(args, args.scenario)
    scenario = load_from_args(args, schema=HilScenario)
    reference = None
    if args.reference is not None:
        try:
            reference = reference_from_folder(args.reference, scenario)
        except (UserError, ValueError) as e:
            raise UsageError(f"--reference: {flag_text(e)}") from None
    with claim_run_folder(out, scenario, HIL_PRODUCTS, args.force):
        compile_note = _FirstRunCompile("hil")
        try:
            _stderr(f"docksim hil: {args.scenario} from {args.scenario_file}")
            compile_note.begin()
            if args.reference is not None:
                _stderr(f"docksim hil: the numerical reference from {args.reference}")
            # The reference (run now unless given), its warnings, the commanded path
            # checked against the hexapod's workspace: all in the library's session.
            session = HilSession(scenario)
            session.reset(scenario, args.scenario, reference)
            reference = session.reference
            if session.reference_wall_time_s is not None:
                _stderr(f"docksim hil: numerical reference {reference.summary['status']} in {session.reference_wall_time_s:.2f} s")
            for line in session.warnings:
                _stderr(f"docksim hil: warning: {line}")
            sim = session.sim
            status = (lambda: sim.lateness.status() if sim.lateness is not None else "") if args.realtime else None
            label = "HIL" + (" real time" if args.realtime else "")
            with SimProgress(scenario.duration, label=label, enabled=not args.no_progress, status=status) as progress:
                with signals.deferred():  # Only the loop itself is interruptible (runner.advance).
                    hil = sim.run([progress], realtime_rate=1.0 if args.realtime else 0.0)
                    progress.close(hil.run.t_step[-1] if len(hil.run.t_step) else None)
            compile_note.end()
        except KeyboardInterrupt:
            compile_note.__exit__(KeyboardInterrupt)
            _stderr(f"docksim hil: interrupted ({signals.received_name() or 'KeyboardInterrupt'}) before the HIL run; nothing written")
            return signals.exit_code(130)
        summary, comparison = write_outputs(out, write_hil_run, hil, reference, out)
        try:
            if signals.received() is None and not args.no_recording:
                meshcat = _start_meshcat(False)
                if meshcat is not None:
                    from docksim_drake.report.rig_visualization import write_hil_visualization

                    _stderr(write_hil_visualization(meshcat, hil, summary, out, preview=not args.no_preview)
                            + ("; preview.png skipped: --no-preview" if args.no_preview else ""))
            if signals.received() is None and not args.no_report:
                from docksim_drake.report.run_report import make_report, verdict_line

                try:
                    report = make_report(out)
                    _stderr(f"report in {report.html} ({report.wall_time_s:.1f} s); " + verdict_line(report.requirements))
                except (UserError, ValueError) as e:
                    _stderr(f"docksim hil: no report: {e}")
        except KeyboardInterrupt:
            _stderr("docksim hil: interrupted: recording.html, preview.png and the report skipped")
    with signals.deferred():
        present = set(os.listdir(out))
        written = [name + ("/" if name == "plots" else "") for name in HIL_PRODUCTS if name in present]
        if signals.received() is not None:
            _stderr(f"docksim hil: {signals.received_name()}: stopped; the run is saved in {out}/ ({', '.join(written)})")
        _stdout(f"{args.scenario}: {hil.status}" + (f" ({hil.run.message})" if hil.run.message else ""))
        _stdout(result_table(summary))
        _stdout(hil_table(summary, comparison))
        _stdout(f"results in {out}/ ({', '.join(written)})")
    return run_exit_code(hil.status)


def hil_table(summary: dict, comparison: dict) -> str:
    """The HIL block of the result table, and the comparison's verdict."""
    from docksim_drake.report.hil_report import verdict_text

    h, d = summary["hil"], comparison["deltas"]

    def rel(delta):
        return "—" if delta["relative"] is None else f"{delta['relative'] * 100:+.2f} %"

    def restitution(values):
        return ", ".join("—" if v is None else f"{v:.3f}" for v in values) or "—"

    rows = [
        ("rig", f"{h['rig']} at {h['rate_hz']:g} Hz"),
        ("interlock", "—" if h["interlock"] is None else f"{h['interlock']['reason']} at {h['interlock']['time_s']:.4f} s "
                                                           f"({'—' if h['interlock']['value'] is None else format(h['interlock']['value'], '.6g')}, "
                                                           f"limit {h['interlock']['limit']:.6g})"),
        ("tracking error rms / max", f"{h['tracking_error_m']['rms'] * 1e3:.4f} mm / {h['tracking_error_m']['max'] * 1e3:.4f} mm"),
        ("FK iterations max / mean", f"{h['fk_iterations']['max']} / {h['fk_iterations']['mean']:.2f}"),
        ("restitution spacecraft", restitution(h["restitution"]["hil"])),
        ("restitution hardware", restitution(h["restitution"]["hardware"])),
        ("restitution reference", restitution(h["restitution"]["reference"])),
        ("friction chatter rms", f"{h['friction_chatter']['rms_N']:.3g} N"),
        ("loop delay measured", "—" if h["loop_delay"] is None or h["loop_delay"]["total_samples"] is None else
         f"{h['loop_delay']['total_samples']:.2f} samples ({h['loop_delay']['total_s'] * 1e3:.3f} ms; configured "
         f"{h['loop_delay']['configured_total_samples']:.2f})"),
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
        ("verdict", verdict_text(comparison)),
    ]
    width = max(len(k) for k, _ in rows)
    return "\n".join(f"  {k:<{width}}  {v}" for k, v in rows)


def cmd_verify(args) -> int:
    from docksim_drake.run.run_folder import RunFolder
    from docksim_drake.report.verification import run_verification, summary_table

    out = out_folder(args, "verification")
    mode = "quick suite" if args.quick else "full suite"
    with RunFolder(out, role="output folder", products=VERIFY_PRODUCTS, force=args.force):
        _stderr(f"docksim verify: {mode}, results into {out}/")
        try:
            report = run_verification(out, quick=args.quick, log=_stderr)
        except KeyboardInterrupt:
            _stderr(f"docksim verify: interrupted ({signals.received_name() or 'KeyboardInterrupt'}); nothing written")
            return signals.exit_code(130)
    _stdout(f"verification {'PASSED' if report['passed'] else 'FAILED'} ({report['wall_time_s']:.1f} s)")
    _stdout(summary_table(report))
    _stdout(f"results in {out}/ (verification.json, verification.html, plots/)")
    return signals.exit_code(EXIT_OK if report["passed"] else EXIT_FAILED)


def cmd_sweep(args) -> int:
    from docksim_drake.run.run_folder import RunFolder, check_file, default_run_folder
    from docksim_drake.sweep.campaign import DaskExecutor, SweepError, check_database, check_workers, load_sweep_spec, run_sweep
    from docksim_drake.sweep.report import make_sweep_report, report_table

    try:
        check_workers(args.workers)
    except SweepError as e:
        raise UsageError(flag_text(e)) from None
    spec, _, base_text = load_sweep_spec(args.spec, model=args.model)
    out = args.out or (args.db.parent if args.db else default_run_folder(spec.name))
    db = args.db or out / "sweep.sqlite"
    if args.db is not None:
        check_file(db, "database")
    executor = None
    try:
        # Everything checked, and the cluster connected, before anything is created.
        check_database(spec, db, base_text)
        if args.dask_scheduler:
            executor = DaskExecutor(args.dask_scheduler)
    except SweepError as e:
        raise UsageError(flag_text(e)) from None
    try:
        # A sweep folder is resumed, not replaced: claimed (locked) as it is.
        folder = RunFolder(out, role="output folder", reuse=out.is_dir())
    except BaseException:
        if executor is not None:
            executor.close()
        raise
    with folder:
        _stderr(f"docksim sweep: {spec.name} ({spec.model} model, base {spec.base_name}), {spec.case_count} cases"
                + (f" before up to {spec.refine} rounds of refinement" if spec.refine else "") + f", database {db}")
        try:
            result = run_sweep(spec, db, base_text=base_text, workers=args.workers, scheduler=args.dask_scheduler,
                               progress=not args.no_progress, log=_stderr, executor=executor)
        except SweepError as e:
            raise UsageError(flag_text(e)) from None
        _stdout(f"{spec.name}: {result.status}: {result.cases_run} cases run now ({result.failures} failed or invalid) in "
                f"{result.wall_time_s:.1f} s, {result.cases_per_min:.1f} cases/min on {result.executor}; {result.cases_total} in the database")
        if result.status == "interrupted" or signals.received() is not None:
            _stderr(f"docksim sweep: interrupted; the finished cases are in {db}; run again with --db {db} to finish")
            return signals.exit_code(130)
        if result.status == "failed":
            _stderr(f"docksim sweep: {result.message}")
            return EXIT_FAILED
        with signals.deferred():
            report = make_sweep_report(db, out)
    with signals.deferred():
        _stdout(report_table(report.summary))
        _stdout(f"results in {out}/ ({db.name}, report.html, sweep_summary.json, plots/"
                + (", worst_docked_case.yaml)" if report.worst_case_file else ")"))
    return signals.exit_code(EXIT_OK)


def cmd_rig_design(args) -> int:
    from docksim_drake.sweep.rig_design import load_rig_design_spec, run_rig_design
    from docksim_drake.sweep.rig_design_report import make_rig_design_report, recommendation_table
    from docksim_drake.run.run_folder import RunFolder, check_file, default_run_folder
    from docksim_drake.sweep.campaign import SweepError

    from docksim_drake.sweep.rig_design import inspect_rig_database
    from docksim_drake.sweep.campaign import DaskExecutor, check_workers

    try:
        check_workers(args.workers)
    except SweepError as e:
        raise UsageError(flag_text(e)) from None
    spec = load_rig_design_spec(args.spec)
    out = args.out or (args.db.parent if args.db else default_run_folder(spec.name))
    db = args.db or out / "rig_design.sqlite"
    if args.db is not None:
        check_file(db, "database")
    try:  # Everything checked, and the cluster reached, before anything is created.
        inspect_rig_database(db)
    except ValueError as e:
        raise UsageError(f"--db: {e}") from None
    if args.dask_scheduler:
        try:
            DaskExecutor(args.dask_scheduler).close()
        except SweepError as e:
            raise UsageError(flag_text(e)) from None
    with RunFolder(out, role="output folder", reuse=out.is_dir()):
        _stderr(f"docksim rig-design: {spec.name}: {len(spec.cases)} cases, {len(spec.dimensions)} dimensions, "
                f"modes {', '.join(m.name for m in spec.modes)}; database {db}")
        try:
            result = run_rig_design(spec, db, workers=args.workers, scheduler=args.dask_scheduler, progress=not args.no_progress, log=_stderr)
        except SweepError as e:
            raise UsageError(flag_text(e)) from None
        _stdout(f"{spec.name}: {result.status}: {result.rigs_run} rigs evaluated now ({result.failures} failed to run) in "
                f"{result.wall_time_s:.1f} s on {result.executor}; {result.rigs_total} in the database")
        if result.status == "interrupted" or signals.received() is not None:
            _stderr(f"docksim rig-design: interrupted; the evaluated rigs are in {db}; run again with --db {db} to finish")
            return signals.exit_code(130)
        if result.status == "failed":
            _stderr(f"docksim rig-design: {result.message}")
            return EXIT_FAILED
        with signals.deferred():
            report = make_rig_design_report(spec, db, out)
    with signals.deferred():
        _stdout(recommendation_table(report.requirements))
        _stdout(f"results in {out}/ ({db.name}, rig_requirements.json, report.html, plots/)")
    return signals.exit_code(EXIT_OK)


def cmd_report(args) -> int:
    from docksim_drake.report.run_report import make_report, requirements_table, verdict_line
    from docksim_drake.run.run_schema import ReportError
    from docksim_drake.report.requirements import DEFAULT_ACCURACY_FRACTION, DEFAULT_RIG_FILE, DEFAULT_SAFETY_FACTOR, DEFAULT_SAMPLES_PER_CONTACT
    from docksim_drake.run.run_folder import RunFolder

    if args.run_dir.is_file():  # A sweep database (docksim sweep), not a run folder.
        from docksim_drake.sweep.report import make_sweep_report, report_table

        with open(args.run_dir, "rb") as f:  # SQLite would make any other file a database.
            if f.read(16) != b"SQLite format 3\x00":
                raise UsageError(f"RUN_DIR|DB: {args.run_dir} is neither a run folder nor a sweep database")
        with RunFolder(args.run_dir.parent, role="run folder", reuse=True), signals.deferred():
            report = make_sweep_report(args.run_dir)
        _stdout(report_table(report.summary))
        _stdout(f"report in {report.html} (plots/, sweep_summary.json; {report.wall_time_s:.1f} s)")
        return signals.exit_code(EXIT_OK)
    with RunFolder(args.run_dir, role="run folder", reuse=True):
        try:
            result = make_report(
                args.run_dir,
                rig_file=DEFAULT_RIG_FILE if args.rig is None else args.rig,
                safety_factor=DEFAULT_SAFETY_FACTOR if args.safety_factor is None else args.safety_factor,
                samples_per_contact=DEFAULT_SAMPLES_PER_CONTACT if args.samples_per_contact is None else args.samples_per_contact,
                accuracy_fraction=DEFAULT_ACCURACY_FRACTION if args.accuracy_fraction is None else args.accuracy_fraction,
            )
        except ReportError as e:
            raise UsageError(f"RUN_DIR: {flag_text(e)} (docksim numerical --out DIR writes a run folder)") from None
        except KeyboardInterrupt:
            _stderr(f"docksim report: interrupted ({signals.received_name() or 'KeyboardInterrupt'}); nothing written")
            return signals.exit_code(130)
    with signals.deferred():
        _stdout(requirements_table(result.requirements))
        _stdout(verdict_line(result.requirements))
        _stdout(f"report in {result.html} (plots/ with {len(result.plots)} figures, requirements.json; {result.wall_time_s:.1f} s)")
    return signals.exit_code(EXIT_OK)


def cmd_view(args) -> int:
    from docksim_drake.report.visualization import serve_run_forever

    if not (args.run_dir / "recording.html").is_file():
        raise UsageError(f"RUN_DIR: no recording.html in {args.run_dir}")
    if not 0 <= args.port <= 65535:
        raise UsageError(f"--port: must be in 0..65535, got {args.port}")
    try:
        code = serve_run_forever(args.run_dir, args.port)
    except OSError as e:
        raise UsageError(f"--port: cannot serve on localhost:{args.port}: {e.strerror or e}") from None
    return signals.exit_code(code)


def _add_numerical_command(sub) -> None:
    """`docksim numerical` and its arguments."""
    from docksim_drake.model.scenario import DEFAULT_SCENARIO_FILE, DEFAULT_SCENARIO_NAME

    p = add_subcommand(sub, "numerical", help="run a scenario through the numerical docking diagram")
    _add_scenario_arguments(p, DEFAULT_SCENARIO_FILE, DEFAULT_SCENARIO_NAME)
    _add_out_arguments(p, "run folder (default: runs/<scenario>-<UTC timestamp>/)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.add_argument("--no-report", action="store_true", help="skip the report (plots/, report.html, requirements.json)")
    p.add_argument("--meshcat", action="store_true", help="show the run live in Meshcat (prints its localhost URL; waits for a browser)")
    p.add_argument("--no-preview", action="store_true", help="skip preview.png (the headless-browser screenshot of recording.html)")
    p.set_defaults(func=cmd_numerical)


def _add_hil_command(sub) -> None:
    """`docksim hil` and its arguments."""
    from docksim_drake.model.hil_scenario import DEFAULT_HIL_FILE, DEFAULT_HIL_SCENARIO

    p = add_subcommand(
        sub,
        "hil",
        help="run a scenario through the HIL rig twin and compare it with the numerical model",
        description="Simulate the hardware-in-the-loop rig (a Stewart platform carrying the probe, a force/torque "
        "reaction table carrying the drogue, closed through the spacecraft dynamics at the loop rate) and compare "
        "it with the numerical model on the same scenario.",
    )
    _add_scenario_arguments(p, DEFAULT_HIL_FILE, DEFAULT_HIL_SCENARIO)
    _add_out_arguments(p, "run folder (default: runs/<scenario>-<UTC timestamp>/)")
    p.add_argument("--reference", type=path_argument, metavar="RUN_DIR", help="numerical run folder to compare with (default: run the numerical model now)")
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


def _add_verify_command(sub) -> None:
    """`docksim verify` and its arguments."""
    p = add_subcommand(
        sub,
        "verify",
        help="verify the contact physics against analytic results and conservation laws",
        description="Run the verification cases of docs/physics.md (Hertz impact, restitution laws, conservation, "
        "passivity, convergence, geometry, friction) through the product's own systems and write "
        "verification.json and a self-contained verification.html.  Exit code 0 when every gated row "
        "passes, 1 otherwise.",
    )
    _add_out_arguments(p, "output folder (default: runs/verification-<UTC timestamp>/)")
    p.add_argument(
        "--quick", action="store_true", help="fewer speeds and grid points, coarser brute-force sampling (well under a minute)"
    )
    p.set_defaults(func=cmd_verify)


def _add_report_command(sub) -> None:
    """`docksim report` and its arguments."""
    from docksim_drake.report.requirements import DEFAULT_ACCURACY_FRACTION, DEFAULT_SAFETY_FACTOR, DEFAULT_SAMPLES_PER_CONTACT

    p = add_subcommand(
        sub,
        "report",
        help="figures, report.html and the rig's hardware requirements of a run folder",
        description="Write plots/*.png, requirements.json and a self-contained report.html into RUN_DIR "
        "(a folder written by docksim numerical), and check the hardware requirements the run puts on "
        "the HIL rig against a rig specification.",
    )
    p.add_argument("run_dir", type=path_argument, metavar="RUN_DIR|DB",
                   help="run folder (summary.json, timeseries.npz, scenario.yaml), or a sweep database (docksim sweep)")
    p.add_argument(
        "--rig",
        type=path_argument,
        default=None,
        metavar="FILE",
        help="rig specification YAML (default: models/rig_thesis_table_5_1.yaml, the thesis's Table 5.1)",
    )
    p.add_argument(
        "--safety-factor",
        type=float,
        default=None,
        metavar="F",
        help=f"factor (≥ 1) on the peak contact force (default: {DEFAULT_SAFETY_FACTOR:g})",
    )
    p.add_argument(
        "--samples-per-contact",
        type=int,
        default=None,
        metavar="N",
        help=f"loop samples needed within the shortest contact; sets the loop rate (default: {DEFAULT_SAMPLES_PER_CONTACT})",
    )
    p.add_argument(
        "--accuracy-fraction",
        type=float,
        default=None,
        metavar="F",
        help=f"positioning accuracy needed, as a fraction in (0, 1] of the peak penetration (default: {DEFAULT_ACCURACY_FRACTION:g})",
    )
    p.set_defaults(func=cmd_report)


def _add_sweep_command(sub) -> None:
    """`docksim sweep` and its arguments."""
    p = add_subcommand(
        sub,
        "sweep",
        help="run a grid or Monte Carlo sweep of a scenario into an SQLite file (resumable)",
        description="Run the cases of a sweep spec (diagrams/sweeps/*.yaml) in local worker processes or on a "
        "dask.distributed cluster; every finished case is a row of the SQLite database, a rerun with the same "
        "--db runs only the missing cases; then write report.html into --out.",
    )
    p.add_argument("spec", type=path_argument, metavar="SPEC.yaml", help="sweep spec, e.g. diagrams/sweeps/capture_envelope.yaml")
    p.add_argument("--workers", type=int, help="local worker processes (default: the core count; 1 runs in this process)")
    p.add_argument("--dask-scheduler", metavar="ADDRESS", help="run on this dask.distributed scheduler, e.g. tcp://10.0.0.5:8786")
    p.add_argument("--db", type=path_argument, metavar="FILE", help="SQLite database (default: OUT/sweep.sqlite); an existing one is resumed")
    p.add_argument("--out", type=path_argument, help="results folder (default: the database's folder, else runs/<spec>-<UTC timestamp>/)")
    p.add_argument("--model", help="model to run (default: the spec's model, else numerical)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.set_defaults(func=cmd_sweep)


def _add_rig_design_command(sub) -> None:
    """`docksim rig-design` and its arguments."""
    p = add_subcommand(
        sub,
        "rig-design",
        help="find the least demanding HIL rig that reproduces a set of dockings (resumable)",
        description="Search the rig space of a rig-design spec (diagrams/rig_design/*.yaml) for every compensation mode: "
        "bisection along each dimension, then refinement where the verdicts change; every evaluated rig is a row of "
        "the SQLite database, a rerun with the same --db evaluates only the missing rigs; then write "
        "rig_requirements.json and report.html into --out.",
    )
    p.add_argument("spec", type=path_argument, metavar="SPEC.yaml", help="rig-design spec, e.g. diagrams/rig_design/thesis.yaml")
    p.add_argument("--workers", type=int, help="local worker processes (default: the core count; 1 runs in this process)")
    p.add_argument("--dask-scheduler", metavar="ADDRESS", help="run on this dask.distributed scheduler, e.g. tcp://10.0.0.5:8786")
    p.add_argument("--db", type=path_argument, metavar="FILE", help="SQLite database (default: OUT/rig_design.sqlite); an existing one is resumed")
    p.add_argument("--out", type=path_argument, help="results folder (default: the database's folder, else runs/<spec>-<UTC timestamp>/)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.set_defaults(func=cmd_rig_design)


def _add_view_command(sub) -> None:
    """`docksim view` and its arguments."""
    p = add_subcommand(sub, "view", help="serve a run folder's recording.html on localhost (Ctrl-C ends)")
    p.add_argument("run_dir", type=path_argument, metavar="RUN_DIR", help="run folder written by docksim numerical")
    p.add_argument("--port", type=int, default=0, help="port on localhost (default: any free port)")
    p.set_defaults(func=cmd_view)


def _add_bench_command(sub) -> None:
    """`docksim bench` and its arguments."""
    from docksim_drake.model.scenario import DEFAULT_SCENARIO_FILE, DEFAULT_SCENARIO_NAME

    p = add_subcommand(
        sub,
        "bench",
        help="time the numerical diagram, the HIL rig and sweeps (docs/performance.md)",
        description="Time the numerical diagram on a scenario (default: the thesis worst case), the HIL rig on "
        "IdealThesis and DefaultThesis unpaced, and sweeps with 1 and 2 workers; every figure is the median of "
        "--repeat runs, with the time per call of each system.  Prints tables and writes the JSON to --out.",
    )
    _add_scenario_arguments(p, DEFAULT_SCENARIO_FILE, DEFAULT_SCENARIO_NAME)
    p.add_argument(
        "--diagram", choices=("numerical", "hil", "sweep", "all"), default="numerical", help="what to time (default: numerical)"
    )
    p.add_argument("--repeat", type=int, default=3, help="runs of each, the figures their medians (default: 3)")
    p.add_argument("--out", type=path_argument, default=Path("bench.json"), help="the JSON results (default: bench.json)")
    p.set_defaults(func=cmd_bench)


def build_parser() -> argparse.ArgumentParser:
    """The `docksim` parser: the global options, then one subcommand per `_add_*_command`."""
    parser = _Parser(
        prog="docksim", description="Probe-and-drogue docking of two free-floating spacecraft, simulated with Drake."
    )
    parser.add_argument("--debug", action="store_true", default=False, help="show the traceback of an unexpected error")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    _add_numerical_command(sub)
    _add_hil_command(sub)
    _add_verify_command(sub)
    _add_report_command(sub)
    _add_sweep_command(sub)
    _add_rig_design_command(sub)
    _add_view_command(sub)
    _add_bench_command(sub)
    return parser


# The modules each command uses, imported before it starts with signals deferred (a
# command added here imports what it needs; unknown commands import the common set).
PRELOAD = {
    "numerical": ("docksim_drake.run.runner", "docksim_drake.run.numerical_run", "docksim_drake.core.progress",
                  "docksim_drake.report.visualization", "docksim_drake.report.run_report"),
    "hil": ("docksim_drake.run.hil_run", "docksim_drake.model.hil_scenario", "docksim_drake.run.runner", "docksim_drake.core.progress",
            "docksim_drake.physics.stewart", "docksim_drake.report.visualization", "docksim_drake.report.run_report"),
    "sweep": ("docksim_drake.sweep.campaign", "docksim_drake.sweep.report"),
    "rig-design": ("docksim_drake.sweep.campaign", "docksim_drake.sweep.rig_design", "docksim_drake.sweep.rig_design_report"),
    "bench": ("docksim_drake.run.runner", "docksim_drake.run.numerical_run"),
    "verify": ("docksim_drake.report.verification",),
    "report": ("docksim_drake.report.run_report", "docksim_drake.sweep.report"),
    "view": ("docksim_drake.report.visualization",),
}
COMMON_PRELOAD = ("docksim_drake.run.runner", "docksim_drake.run.numerical_run", "docksim_drake.report.run_report")


def _preload(command: str) -> None:
    import importlib

    for name in PRELOAD.get(command, COMMON_PRELOAD):
        importlib.import_module(name)


MAX_ERROR_CHARS = 600  # The longest error line: a value echoed in it (a 100 kB --set value) is cut [characters].


def _error_text(e: BaseException) -> str:
    """A user error's message on one line, at most MAX_ERROR_CHARS long (the field it
    names comes first)."""
    text = " ".join(flag_text(e).split())
    return text if len(text) <= MAX_ERROR_CHARS else f"{text[:MAX_ERROR_CHARS]}… ({len(text)} characters in all)"


def _one_line(e: BaseException) -> str:
    text = " ".join(str(e).split())
    return f"{type(e).__name__}: {text[:300]}" if text else type(e).__name__


def main(argv=None) -> int:
    """Runs one command; returns its exit code (README, "When things go wrong"):
    0 done, 1 diverged / verification or sweep failed, 2 bad input or output location,
    3 an unexpected error (a bug: --debug shows the traceback), 4 a HIL run stopped by
    an interlock, 130/143 SIGINT/SIGTERM."""
    exiting = argv is None  # The program's own main: the process ends right after.
    argv = list(sys.argv[1:] if argv is None else argv)
    debug = "--debug" in argv[: argv.index("--")] if "--" in argv else "--debug" in argv
    started = False
    with signals.handling(exiting=exiting):
        try:
            try:
                sys.stdout.reconfigure(errors="backslashreplace")
            except (AttributeError, ValueError):
                pass
            # The heavy imports, with signals deferred: a signal inside an extension
            # module's initialization would surface as an ImportError.
            with signals.deferred():
                parser = build_parser()
                args = parser.parse_args(argv)
                _preload(args.command)
            with signals.interruptible():  # A signal during the imports stops here.
                pass
            started = True
            return args.func(args)
        except SystemExit as e:  # --help, or a command that exits by itself.
            return e.code if isinstance(e.code, int) else EXIT_USAGE
        except UserError as e:
            _stderr(f"docksim: error: {_error_text(e)}")
            return signals.exit_code(EXIT_USAGE) if signals.received() is not None else EXIT_USAGE
        except KeyboardInterrupt:  # Outside a simulation (which keeps its results itself).
            name = signals.received_name() or "KeyboardInterrupt"
            _stderr(f"docksim: interrupted ({name})" + ("" if started else "; nothing written"))
            return signals.exit_code(130)
        except RecursionError as e:
            if debug:
                import traceback

                traceback.print_exc()
            _stderr(f"docksim: error: an input nested too deeply ({_one_line(e)[:120]})")
            return EXIT_USAGE
        except Exception as e:  # The last resort: a bug, in one line.
            if signals.received() is not None and not debug:
                # A library that a signal cut short may fail in its own way: still the
                # signal's doing, not a bug.
                _stderr(f"docksim: interrupted ({signals.received_name()}): {_one_line(e)[:200]}")
                return signals.exit_code(130)
            if debug:
                import traceback

                traceback.print_exc()
            _stderr(
                f"docksim: internal error: {_one_line(e)} — this is a bug; "
                + ("the traceback is above" if debug else "run again with --debug for the traceback")
            )
            return signals.exit_code(EXIT_INTERNAL)


if __name__ == "__main__":
    sys.exit(main())
