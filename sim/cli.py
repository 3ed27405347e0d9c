"""The ``invariance`` command line.

    invariance assemble CHAIN_OR_ROBOT_NAME [--urdf PATH] [--json]
    invariance indices ROBOT [--samples N] [--json]
    invariance run [CONFIG.yaml | NAME] [--out DIR] [--set key=value ...] [--no-plots] [--quiet]
                   [--video | --gif] [--fps N] [--resolution WxH] [--replay] [--parquet]
    invariance replay RUN_DIR [--out FILE.html] [--fps N]
    invariance regress [EXPERIMENT ...] [--update-baseline] [--quiet]
    invariance sweep SWEEP [--out DIR] [--workers N | --scheduler tcp://HOST:8786] [--resume]
                     [--only K[,K..]] [--export K FILE.yaml] [--compare BASELINE] [--no-plots] [--quiet]
    invariance list robots|modules|experiments|sweeps
    invariance compile ROBOT [--points N[,N..]] [--quiet]

Progress (``run``, ``regress``, ``sweep``) goes to stderr: tqdm bars on a terminal, a few lines otherwise
(:mod:`sim.progress`); ``--quiet`` turns it off. Results go to stdout.
    invariance --version

Exit codes: 0 done; 1 ``regress`` or ``sweep --compare`` found drift, or an internal error (a bug: one line, ``--debug``
for the traceback); 2 a user error (one line on stderr: a bad argument, experiment, robot,
``--set``, an ``--out`` that is a file or that another run is writing); 130 Ctrl-C (the line says
where the partial output was kept; the previous ``--out`` folder is left as it was, see
:mod:`sim.run_output`). ``--debug`` (anywhere) prints the traceback of an error as well.

``--configs DIR`` (before or after the command; repeatable) adds a configuration directory with the
user's own modules/, robots/, experiments/ on top of the shipped ones, above ``INVARIANCE_CONFIGS``.
"""
from __future__ import annotations

import argparse
import json
import sys

import numpy as np


def _fmt_limit(lo: float, hi: float, revolute: bool) -> str:
    if revolute:
        return f"[{np.degrees(lo):7.1f}, {np.degrees(hi):7.1f}] deg"
    return f"[{lo:7.3f}, {hi:7.3f}] m"


def cmd_assemble(args) -> int:
    """``invariance assemble``: print the robot's joints, tool pose and M(0) (or JSON); optionally write its URDF."""
    from modules import assemble

    robot = assemble(args.robot)
    if args.urdf:
        robot.to_urdf(args.urdf)
    summary = robot.summary()
    if args.json:
        print(json.dumps(summary, indent=2))
        return 0
    print(f"robot: {robot.name}")
    for chain in robot.chains:
        print(f"chain: {chain}")
    print(f"joints: {robot.dof}    total mass: {robot.total_mass:.3f} kg")
    header = f"{'#':>2}  {'joint':<18} {'type':<9} {'limits':<24} {'vel':>8} {'torque':>8} {'gear':>6} {'r²·I_rot':>9}"
    print(header)
    print("-" * len(header))
    for i, j in enumerate(robot.joints):
        rev = j.type == "revolute"
        vel = f"{np.degrees(j.velocity_limit):6.1f}°/s" if rev else f"{j.velocity_limit:6.3f}m/s"
        print(f"{i + 1:>2}  {j.name:<18} {j.type:<9} {_fmt_limit(j.lower, j.upper, rev):<24} {vel:>8} "
              f"{j.torque_limit:8.1f} {j.gear_ratio:6.0f} {j.gear_ratio ** 2 * j.rotor_inertia:9.4f}")
    T = np.array(summary["tool_pose"])
    print(f"tool pose at q = 0 ({robot.tool_frames[0]}):")
    for row in T:
        print("  [" + "  ".join(f"{v:8.4f}" for v in row) + "]")
    print("mass matrix at q = 0 (kg m², with reflected rotor inertias):")
    for row in summary["mass_matrix_q0"]:
        print("  [" + "  ".join(f"{v:8.4f}" for v in row) + "]")
    if args.urdf:
        print(f"URDF written to {args.urdf}")
    return 0


def cmd_indices(args) -> int:
    """``invariance indices``: the Table 2.4 manipulability indices of a robot and of its comparison robot."""
    from invariance.measures.indices import format_table, manipulability_indices
    from modules import assemble, available_robots

    if args.robot not in available_robots():
        assemble(args.robot)  # a chain, or the one-line "unknown robot ...; did you mean ...?"
    other = args.compare or (f"{args.robot}_no_offset" if f"{args.robot}_no_offset" in available_robots() else None)
    if other is None:
        raise KeyError(f"no robot to compare {args.robot!r} with: give --compare ROBOT")
    a = manipulability_indices(args.robot, samples=args.samples, seed=args.seed)
    b = manipulability_indices(other, samples=args.samples, seed=args.seed)
    if args.json:
        print(json.dumps({args.robot: a, other: b}, indent=2))
    else:
        print(f"Table 2.4 indices: {args.robot} (wOffset) vs {other} (woOffset), tool point, q2..q5 sampled")
        print(format_table(a, b))
    return 0


DEFAULT_EXPERIMENT = "indy7_singular_approach"


def cmd_run(args) -> int:
    """``invariance run``: run an experiment, write its files (and plots) and print its metrics."""
    import time
    from pathlib import Path

    from .console import metrics_listing, safety_table
    from .experiment import Experiment
    from .experiment_files import slug
    from .progress import Progress
    from .run_output import check_output_dir, ensure_unlocked

    exp = Experiment.load(args.config or DEFAULT_EXPERIMENT, args.set)
    assert exp.path is not None  # load() keeps the file's path
    if args.video:  # a bad --fps/--resolution is the one line printed, before the run
        from .video import check_options

        check_options(args.video, args.fps, args.resolution)
    if args.parquet:  # without the extra, the one line printed, before the run
        from .recorder import require_parquet

        require_parquet()
    if args.replay and exp.kind != "safety":
        from .replay import ReplayError

        raise ReplayError(f"--replay: replays are made of safety experiments, not of kind {exp.kind!r}")
    out = Path(args.out) if args.out else Path("runs") / slug(exp.path.stem)
    check_output_dir(out)  # before the first line, so that a bad or busy --out is the one line printed
    ensure_unlocked(out)
    t0 = time.perf_counter()
    print(f"experiment {exp.path} ({exp.kind}) -> {out}", file=sys.stderr)
    with Progress(quiet=args.quiet) as progress:
        result = exp.run(out, plots=not args.no_plots, progress=progress, video=args.video, fps=args.fps,
                         resolution=args.resolution, parquet=args.parquet, replay=args.replay)
    if result.kind == "safety":
        print(safety_table(result.metrics))
    else:
        for label, metrics in result.metrics.items():
            print(f"{label}:")
            print(metrics_listing(metrics))
    files = ", ".join(str(p.relative_to(out)) for p in result.files)
    print(f"wrote {len(result.files)} files in {out}/ in {time.perf_counter() - t0:.1f} s: {files}")
    return 0


def cmd_regress(args) -> int:
    """``invariance regress``: run the regression experiments against the baseline; 1 if a metric drifted."""
    from pathlib import Path

    from .progress import Progress
    from .regression import DEFAULT_EXPERIMENTS, run_regression
    from .run_output import check_output_dir

    out = Path(args.out or "runs/regression")
    check_output_dir(out, replaced=False)  # written into (each experiment's subfolder replaced)
    experiments = args.experiments or DEFAULT_EXPERIMENTS
    with Progress(quiet=args.quiet, leave=False) as progress:
        rows, png = run_regression(out, experiments, args.set, args.update_baseline,
                                   progress=lambda name: progress.task(name, len(experiments)),
                                   step_progress=progress, rtol=args.rtol)
    drift = [r for r in rows if r["drift"]]
    new = [r for r in rows if r["new"]]
    for r in drift:
        print(f"DRIFT {r['experiment']} / {r['controller']} / {r['metric']}: "
              f"baseline {r['baseline']} -> {r['current']}")
    print(f"{len(rows)} metrics, {len(drift)} drifted, {len(new)} without baseline; plot: {png}")
    if args.update_baseline:
        print("baseline updated")
        return 0
    return 1 if drift else 0


def cmd_replay(args) -> int:
    """``invariance replay``: write a run directory's replay page (one self-contained HTML file)."""
    import time

    from .replay import write_replay

    t0 = time.perf_counter()
    out = write_replay(args.run_dir, args.out, args.fps)
    print(f"wrote {out} ({out.stat().st_size / 1e6:.2f} MB) in {time.perf_counter() - t0:.1f} s: "
          "open it in a browser (it needs no network)")
    return 0
def _scenario_ids(text: str) -> list[int]:
    """``3``, ``0,5,7`` or ``10-19`` (inclusive ranges) as scenario ids."""
    ids: list[int] = []
    for part in text.split(","):
        part = part.strip()
        lo, sep, hi = part.partition("-")
        if not lo.isascii() or not lo.isdigit() or (sep and (not hi.isascii() or not hi.isdigit())):
            raise argparse.ArgumentTypeError(f"expected scenario ids like 3, 0,5,7 or 10-19, got {text!r}")
        ids += list(range(int(lo), int(hi) + 1)) if sep else [int(lo)]
    return ids


def _export_arg(text: str) -> int:
    if not text.isascii() or not text.isdigit():
        raise argparse.ArgumentTypeError(f"expected a scenario id, got {text!r}")
    return int(text)


def cmd_sweep(args) -> int:
    """``invariance sweep``: run a scenario sweep on Dask, stream its table, write its report."""
    import tempfile
    from pathlib import Path

    from .experiment_files import slug
    from .sweep_config import load_sweep
    from .sweep_report import compare, load_summary, markdown, write_report
    from .sweep_run import export_scenario, run_sweep

    sweep = load_sweep(args.sweep)
    if args.export is not None:
        k, path = args.export
        k = _export_arg(k)
        print(f"scenario {k} of {sweep.name} written to {export_scenario(sweep, k, path)}")
        return 0
    baseline = load_summary(args.compare) if args.compare else None  # a bad --compare fails before the run
    workers = args.workers
    if workers is None and args.only is not None and args.scheduler is None:
        workers = 0  # a few scenarios alone: in this process
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(args.out) if args.out else (Path(tmp) if args.only is not None
                                               else Path("runs") / f"sweep_{slug(sweep.name)}")
        where = "on " + (args.scheduler or ("this process" if workers == 0 else
                                            f"a local cluster of {workers or 'all'} worker(s)"))
        print(f"sweep {sweep.path} ({sweep.spec.scenarios} scenarios x {len(sweep.spec.labels())} controllers) "
              f"{where} -> {out if args.out or args.only is None else '(not kept)'}", file=sys.stderr)
        rows = run_sweep(sweep, out, workers=workers, scheduler=args.scheduler, resume=args.resume,
                         only=args.only, progress=not args.quiet, timeout=args.timeout)
        if args.only is not None:
            _print_rows([r for r in rows if r["scenario"] in set(args.only)])
        summary, files = write_report(sweep, rows, out, plots=not args.no_plots)
        print(markdown(summary).split("\n## ")[0].rstrip())
        if args.out or args.only is None:
            print(f"wrote {out}/results.csv and {', '.join(p.name for p in files)}")
        if baseline is None:
            return 0
        drift = compare(summary, baseline)
        (out / "compare.json").write_text(json.dumps(drift, indent=1) + "\n")
        for label, c in drift["controllers"].items():
            flag = "DRIFT" if c["significant"] else "ok"
            print(f"{flag} {label}: collision rate {c['baseline_rate']} -> {c['current_rate']} over "
                  f"{drift['paired_scenarios']} paired scenarios; {c['newly_colliding']} newly colliding, "
                  f"{c['newly_avoiding']} newly avoiding (McNemar p = {c['p_value']:.3g})")
            for f in c["flips"][:20]:
                print(f"  flipped: scenario {f['scenario']}: collision {f['baseline']} -> {f['current']}")
        return 1 if drift["drift"] else 0


def _print_rows(rows: list[dict]) -> None:
    print(f"{'scenario':>8} {'controller':<28} {'robot':<8} {'approach':<9} {'speed':>6} {'collision':>9} "
          f"{'min dist':>9} {'initial':>8} {'wall [s]':>8}  error")
    for r in rows:
        md, d0 = r.get("min_distance"), r.get("initial_distance")
        print(f"{r['scenario']:>8} {r['controller']:<28} {str(r.get('robot')):<8} {str(r.get('approach')):<9} "
              f"{r.get('speed') or float('nan'):6.3f} {str(r.get('collision')):>9} "
              f"{md if md is not None else float('nan'):9.4f} {d0 if d0 is not None else float('nan'):8.4f} "
              f"{r.get('wall_time') or float('nan'):8.2f}  {r.get('error') or ''}")


def _version() -> str:
    from invariance import __version__

    return __version__


CONFIGS_HELP = ("a configuration directory (subfolders modules/, robots/, experiments/, regression/) whose "
                "files come on top of the shipped ones; repeatable, os.pathsep-separated lists allowed; "
                "searched before $INVARIANCE_CONFIGS")
DEBUG_HELP = "on an error, print the Python traceback too"


def _positive_int(text: str) -> int:
    if not text.strip().lstrip("+").isascii() or not text.strip().lstrip("+").isdigit() or int(text) < 1:
        raise argparse.ArgumentTypeError(f"expected a positive whole number, got {text!r}")
    return int(text)


def _nonnegative_int(text: str) -> int:
    if not text.strip().isascii() or not text.strip().isdigit():
        raise argparse.ArgumentTypeError(f"expected a whole number >= 0, got {text!r}")
    return int(text)


LISTABLE = ("robots", "modules", "experiments", "sweeps")


def cmd_compile(args) -> int:
    """``invariance compile ROBOT``: build the kernels of ROBOT's experiments (and of the default controllers
    at --points) into the kernel cache ahead of time (:mod:`sim.precompile`); one line per controller."""
    import time

    from invariance.cache import cache_dir

    from .precompile import CompiledEntry, compile_robot

    def show(e: CompiledEntry) -> None:
        if not args.quiet:
            print(f"{e.source:<32} {e.controller:<48} {e.seconds:6.2f} s", flush=True)

    t0 = time.perf_counter()
    done = compile_robot(args.robot, args.points, show)
    print(f"{len(done)} controllers of {args.robot} compiled into {cache_dir()} in {time.perf_counter() - t0:.1f} s"
          + ("" if done else " (no experiment uses this robot: try --points 1)"))
    return 0


def _point_counts(text: str) -> list[int]:
    try:
        counts = [int(t) for t in text.split(",") if t.strip()]
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected point counts like 1,10,50, got {text!r}") from None
    if not counts or min(counts) < 1:
        raise argparse.ArgumentTypeError(f"point counts must be integers >= 1, got {text!r}")
    return counts


def cmd_list(args) -> int:
    """``invariance list robots|modules|experiments|sweeps``: names (shipped and from --configs), one per line,
    each with the file it comes from."""
    from modules.config_paths import list_configs

    for name, path in list_configs(args.what).items():
        print(f"{name:<36} {path}")
    return 0


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of the ``invariance`` command (module docstring)."""
    parser = argparse.ArgumentParser(prog="invariance", description="Safe reconfigurable robot arms.")
    parser.add_argument("--version", action="version", version=f"invariance {_version()}")
    parser.add_argument("--configs", action="append", default=[], metavar="DIR", help=CONFIGS_HELP)
    parser.add_argument("--debug", action="store_true", help=DEBUG_HELP)
    common = argparse.ArgumentParser(add_help=False)  # every command also takes --configs after its name
    common.add_argument("--configs", action="append", default=[], dest="configs_after", metavar="DIR",
                        help=CONFIGS_HELP)
    common.add_argument("--debug", action="store_true", dest="debug_after", help=DEBUG_HELP)
    sub = parser.add_subparsers(dest="command", required=True)
    p = sub.add_parser("assemble", parents=[common],
                       help="assemble a robot from connection codes, module names or a robot name")
    p.add_argument("robot", help="e.g. 00010-21114-00212-22214-00512-23112-00101, "
                                 "Base-LargeA:1:180-LinkA-..., or a robot name (modman6, indy7, "
                                 "or one in --configs)")
    p.add_argument("--urdf", metavar="PATH", help="also write the URDF export to PATH")
    p.add_argument("--json", action="store_true", help="print JSON (dof, joints, tool_pose, ...)")
    p.set_defaults(func=cmd_assemble)
    p = sub.add_parser("indices", parents=[common],
                       help="manipulability indices of Table 2.4 (with vs without axis offsets)")
    p.add_argument("robot", help="e.g. modman6 (compared with modman6_no_offset)")
    p.add_argument("--compare", metavar="ROBOT", help="the robot to compare with")
    p.add_argument("--samples", type=_positive_int, default=20000,
                   help="random configurations per robot (default 20000)")
    p.add_argument("--seed", type=int, default=0, help="seed of the random configurations (default 0)")
    p.add_argument("--json", action="store_true", help="print JSON instead of the table")
    p.set_defaults(func=cmd_indices)
    p = sub.add_parser("run", parents=[common],
                       help=f"run a YAML experiment (default: {DEFAULT_EXPERIMENT})")
    p.add_argument("config", nargs="?",
                   help="experiment file, or the name of a shipped experiment or of one in --configs")
    p.add_argument("--out", metavar="DIR", help="output directory (default runs/<name>)")
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                   help="override a key, e.g. --set duration=2 --set controllers.1.k_p=0.5")
    p.add_argument("--no-plots", action="store_true", help="skip the PNG plots")
    p.add_argument("--quiet", action="store_true", help="no progress bars or lines")
    p.add_argument("--parquet", action="store_true",
                   help="also write DIR/<controller>/timeseries.parquet (needs: pip install 'invariance[parquet]')")
    p.add_argument("--video", action="store_const", const="mp4", dest="video", default=None,
                   help="also render each controller's run to DIR/<controller>/run.mp4 (sim.video)")
    p.add_argument("--gif", action="store_const", const="gif", dest="video", help="the same as a GIF (run.gif)")
    p.add_argument("--fps", type=float, default=30.0, help="video frames per second (default 30)")
    p.add_argument("--resolution", default="640x480", metavar="WxH", help="video size (default 640x480)")
    p.add_argument("--replay", action="store_true",
                   help="also write DIR/replay.html: the run in the browser, one offline file (sim.replay)")
    p.set_defaults(func=cmd_run)
    p = sub.add_parser("replay", parents=[common],
                       help="write one self-contained HTML page that replays a run directory in the browser")
    p.add_argument("run_dir", metavar="RUN_DIR", help="a directory written by `invariance run` (safety experiments)")
    p.add_argument("--out", metavar="FILE", help="the page to write (default RUN_DIR/replay.html)")
    p.add_argument("--fps", type=float, default=30.0, help="frames per second of recorded time (default 30)")
    p.set_defaults(func=cmd_replay)
    p = sub.add_parser("regress", parents=[common],
                       help="run experiments and compare their metrics with the stored baseline")
    p.add_argument("experiments", nargs="*", help="experiment names (default: a fast representative set)")
    p.add_argument("--out", metavar="DIR", help="output directory (default runs/regression)")
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE")
    p.add_argument("--rtol", type=float, default=0.05, help="relative tolerance before a metric counts as drift")
    p.add_argument("--update-baseline", action="store_true", help="store the current metrics as the baseline")
    p.add_argument("--quiet", action="store_true", help="no progress bars or lines")
    p.set_defaults(func=cmd_regress)
    p = sub.add_parser("sweep", parents=[common],
                       help="run a scenario sweep (configs/sweeps/NAME.yaml or a file) on Dask and report it")
    p.add_argument("sweep", help="sweep file, or the name of a shipped sweep (invariance list sweeps) or of one "
                                 "in --configs")
    p.add_argument("--out", metavar="DIR", help="output directory (default runs/sweep_<name>; with --only: "
                                                "nothing kept)")
    p.add_argument("--workers", type=_nonnegative_int, default=None, metavar="N",
                   help="worker processes of the embedded local Dask cluster (default: the machine's cores; "
                        "0: run in this process)")
    p.add_argument("--scheduler", metavar="ADDRESS", help="use the Dask cluster of this scheduler, e.g. "
                                                          "tcp://HOST:8786 (dask scheduler + dask worker)")
    p.add_argument("--timeout", type=float, default=10.0, metavar="S",
                   help="seconds to wait for --scheduler (default 10)")
    p.add_argument("--resume", action="store_true", help="run only the scenarios missing from DIR/results.csv")
    p.add_argument("--only", type=_scenario_ids, metavar="K[,K..]",
                   help="run only these scenarios (3, 0,5,7 or 10-19); in this process unless --workers or "
                        "--scheduler is given; their rows are printed")
    p.add_argument("--export", nargs=2, metavar=("K", "FILE.yaml"),
                   help="write scenario K as an experiment file (invariance run FILE.yaml runs it) and exit")
    p.add_argument("--compare", metavar="BASELINE", help="a summary.json or a sweep's output folder: flag collision "
                                                         "rates that changed significantly (exit code 1)")
    p.add_argument("--no-plots", action="store_true", help="skip the PNG plots")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=cmd_sweep)
    p = sub.add_parser("list", parents=[common],
                       help="list the robots, modules, experiments or sweeps (shipped and --configs)")
    p.add_argument("what", choices=LISTABLE)
    p.set_defaults(func=cmd_list)
    p = sub.add_parser("compile", parents=[common],
                       help="build a robot's compiled kernels ahead of time (every experiment on it)")
    p.add_argument("robot", help="a robot name (invariance list robots)")
    p.add_argument("--points", type=_point_counts, default=None, metavar="N[,N..]",
                   help="also the default controllers on N points of the last link")
    p.add_argument("--quiet", action="store_true", help="only the summary line")
    p.set_defaults(func=cmd_compile)
    return parser


def _one_line(exc: BaseException) -> str:
    """A user error as one line: its message's first line (``--debug`` shows all of it)."""
    import yaml
    from pydantic import ValidationError

    if isinstance(exc, ValidationError):
        errors = exc.errors()
        loc = ".".join(str(x) for x in errors[0]["loc"]) if errors else ""
        more = f" (and {len(errors) - 1} more)" if len(errors) > 1 else ""
        text = f"{exc.title}: {loc or '<root>'}: {errors[0]['msg'] if errors else exc}{more}"
    elif isinstance(exc, yaml.MarkedYAMLError):
        mark = exc.problem_mark
        where = f" (line {mark.line + 1}, column {mark.column + 1})" if mark is not None else ""
        text = f"invalid YAML: {exc.problem or exc.context}{where}"
    elif isinstance(exc, KeyError) and exc.args and isinstance(exc.args[0], str):
        text = exc.args[0]  # not its repr
    else:
        text = str(exc) or type(exc).__name__
    lines = [ln.strip() for ln in text.splitlines() if ln.strip()]
    return lines[0] if lines else type(exc).__name__


def _user_errors() -> tuple[type[BaseException], ...]:
    import yaml
    from pydantic import ValidationError

    from modules.errors import InvarianceError

    return (InvarianceError, ValidationError, yaml.YAMLError, KeyError, OSError, SyntaxError)


def main(argv: list[str] | None = None) -> int:
    """``invariance ...``: 0 on success; a user error is one line on stderr and exit code 2, Ctrl-C
    130 (with where the partial output is), an internal error 1; ``--debug`` adds the traceback."""
    import traceback

    from modules.config_paths import extra_config_dirs

    args = build_parser().parse_args(argv)
    debug = args.debug or args.debug_after
    prog = f"invariance {args.command}"

    def fail(message: str, code: int) -> int:
        if debug:
            traceback.print_exc()
        print(f"{prog}: {message}", file=sys.stderr, flush=True)
        return code

    try:
        with extra_config_dirs(args.configs + args.configs_after):
            return args.func(args)
    except KeyboardInterrupt as exc:
        partial = getattr(exc, "partial", None)
        return fail(f"interrupted: partial output in {partial}" if partial else "interrupted", 130)
    except _user_errors() as exc:
        partial = getattr(exc, "partial_output", None)
        return fail(f"error: {_one_line(exc)}" + (f" (partial output in {partial})" if partial else ""), 2)
    except Exception as exc:
        partial = getattr(exc, "partial_output", None)
        where = f"; partial output in {partial}" if partial else ""
        hint = "" if debug else " (run with --debug for the traceback)"
        return fail(f"internal error: {type(exc).__name__}: {_one_line(exc)}{where}{hint}", 1)


if __name__ == "__main__":
    sys.exit(main())
