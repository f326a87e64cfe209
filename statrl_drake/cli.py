"""The ``statrl`` command: list the book's experiments, run one, and look at finished runs.

::

    statrl list
    statrl run NAME [--quick] [--trials K] [--seed S] [--out DIR] [--workers W] [--fresh]
                    [--backend {serial,process,ray}] [--address ADDR]
                    [--set FIELD=VALUE ...] [--no-progress]
    statrl record RUN_DIR [--trial I] [--out FILE.html] [--experiment MODULE]
    statrl show RUN_DIR [--experiment MODULE]
    statrl report [--results DIR] [--out DIR] [--check]

``record`` writes a Meshcat HTML recording of trial ``I``'s learned policy (default 0) on its
robot, from the stored trial, without rerunning anything (experiments with a ``record``
hook, see :mod:`statrl_drake.runs`); ``show`` prints the run's summary as a table (final
means ± standard errors per method, the book's claims and their verdicts). Both import only
a registered experiment, or the module ``--experiment`` names: never one a run's
``config.json`` names (a run directory is data).

``--backend`` says where the trials run (:mod:`statrl_drake.backends`): ``serial`` (the
default for one worker), ``process`` (a pool of ``--workers`` processes, the default for more)
or ``ray`` (one Ray task per trial on the cluster at ``--address``, e.g. ``auto`` for the one
``ray start`` started here or ``HOST:PORT`` of a head node; without it ``RAY_ADDRESS``, else a
local cluster of this machine's cores, started for the run and bound to 127.0.0.1). The
results are the same on every backend, and a run resumes on any of them.

``report`` builds the reproduction report of the stored reference runs
(:mod:`statrl_drake.report`): ``DIR/index.html``, a static page that opens offline, and its
Markdown twin ``DIR/index.md`` (``--out``, default ``report``), from ``--results`` (default
``results`` here, else the repository's ``results/``); ``--check`` instead prints whether
every stored run still matches its experiment's protocol and exits 1 if one does not.

``NAME`` is a name from ``statrl list`` or a full dotted module path of an experiment that follows
the protocol of :mod:`statrl_drake.runner`. The outputs go to ``runs/NAME`` (``runs/NAME-quick``
with ``--quick``) under the current directory unless ``--out`` says otherwise; rerunning into the
same directory resumes. Exit codes: 0 success, 1 a trial failed, 2 bad usage or input (unknown
name, bad argument or ``--set`` value, Ray not installed or its cluster unreachable, a
directory holding another config's trials, a damaged
``trials.jsonl``, an output directory that is a file or cannot be written, a directory in
use), each reported as one line on stderr before anything is created or changed; 130
interrupted (Ctrl-C), 143 terminated (SIGTERM). Both stop the worker processes, keep the
finished trials and can be resumed. ``record`` and ``show`` exit 2 for a directory that is not
a readable run, a trial that has not finished, or an experiment without a ``record`` hook.
"""

from __future__ import annotations

import argparse
import contextlib
import os
import pathlib
import signal
import sys
import threading
from collections.abc import Iterator, Sequence

from statrl_drake.backends import BACKENDS

__all__ = ["build_parser", "main"]

USAGE_ERROR = 2
TRIAL_FAILED = 1
INTERRUPTED = 128 + signal.SIGINT
TERMINATED = 128 + signal.SIGTERM
BROKEN_PIPE = 128 + getattr(signal, "SIGPIPE", 13)


class _Terminated(KeyboardInterrupt):
    """SIGTERM, raised where the main thread is, to take Ctrl-C's path out of the run."""


_SIGTERM_SEEN = threading.Event()
"""Set by the SIGTERM handler: code that catches the :class:`_Terminated` it raises and
raises a plain ``KeyboardInterrupt`` instead (Ray's ``ray.wait`` does) does not turn a
SIGTERM into a Ctrl-C."""


@contextlib.contextmanager
def _sigterm_as_interrupt() -> Iterator[None]:
    """Turn SIGTERM into :class:`_Terminated` for the duration (main thread only); a second
    SIGTERM kills at once (the workers die with this process)."""
    _SIGTERM_SEEN.clear()
    if threading.current_thread() is not threading.main_thread():
        yield
        return

    def handler(signum, frame):
        signal.signal(signal.SIGTERM, signal.SIG_DFL)
        _SIGTERM_SEEN.set()
        raise _Terminated

    previous = signal.signal(signal.SIGTERM, handler)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, previous)


def _positive_int(text: str) -> int:
    return _int_at_least(text, 1)


def _non_negative_int(text: str) -> int:
    return _int_at_least(text, 0)


def _int_at_least(text: str, minimum: int) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected an integer, got {text!r}") from None
    if value < minimum:
        raise argparse.ArgumentTypeError(f"expected an integer >= {minimum}, got {value}")
    return value


def _directory(text: str) -> pathlib.Path:
    if not text.strip():  # pathlib.Path("") is the current directory
        raise argparse.ArgumentTypeError("expected a directory, got an empty path")
    return pathlib.Path(text)


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of ``statrl``."""
    parser = argparse.ArgumentParser(
        prog="statrl",
        description="Experiments of Sugiyama's Statistical Reinforcement Learning, on Drake.",
    )
    commands = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    listing = commands.add_parser("list", help="list the experiments and what each reproduces")
    listing.set_defaults(handler=_list)
    run = commands.add_parser("run", help="run an experiment (resumes into an existing --out)")
    run.set_defaults(handler=_run)
    run.add_argument("name", metavar="NAME", help="an experiment from `statrl list`")
    run.add_argument("--quick", action="store_true", help="a tiny version that runs in seconds")
    run.add_argument(
        "--trials", type=_positive_int, metavar="K", help="run K trials (default: the book's)"
    )
    run.add_argument(
        "--seed", type=_non_negative_int, default=0, metavar="S", help="root seed (default: 0)"
    )
    run.add_argument(
        "--out", type=_directory, metavar="DIR", help="output dir (default: runs/NAME[-quick])"
    )
    run.add_argument(
        "--workers",
        type=_positive_int,
        default=1,
        metavar="W",
        help="worker processes (default: 1)",
    )
    run.add_argument(
        "--backend",
        choices=BACKENDS,
        help="where trials run: serial, process (pool of --workers) or ray (default: serial "
        "for one worker, else process)",
    )
    run.add_argument(
        "--address",
        metavar="ADDR",
        help="the Ray cluster for --backend ray: auto, HOST:PORT or ray://HOST:10001 "
        "(default: $RAY_ADDRESS, else a local cluster)",
    )
    run.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="FIELD=VALUE",
        help="change a Config field, e.g. --set n_iterations=50 (repeatable; after --quick)",
    )
    run.add_argument("--fresh", action="store_true", help="discard trials already in the out dir")
    run.add_argument("--no-progress", action="store_true", help="no progress bar")
    record = commands.add_parser(
        "record", help="write a Meshcat HTML of a finished run's learned policy"
    )
    record.set_defaults(handler=_record)
    record.add_argument("run_dir", type=pathlib.Path, metavar="RUN_DIR", help="a run's --out")
    record.add_argument(
        "--trial", type=_non_negative_int, default=0, metavar="I", help="trial (default: 0)"
    )
    record.add_argument(
        "--out",
        type=pathlib.Path,
        metavar="FILE",
        help="the HTML file (default: RUN_DIR/NAME-trialI.html)",
    )
    show = commands.add_parser("show", help="print a finished run's summary as a table")
    show.set_defaults(handler=_show)
    show.add_argument("run_dir", type=pathlib.Path, metavar="RUN_DIR", help="a run's --out")
    report = commands.add_parser(
        "report", help="build the reproduction report of the stored results (HTML, Markdown)"
    )
    report.set_defaults(handler=_report)
    report.add_argument(
        "--results",
        type=_directory,
        metavar="DIR",
        help="the stored results (default: ./results, else the repository's results/)",
    )
    report.add_argument(
        "--out", type=_directory, default=pathlib.Path("report"), metavar="DIR",
        help="where index.html and index.md go (default: report)",
    )  # fmt: skip
    report.add_argument(
        "--check",
        action="store_true",
        help="only check that every stored run still matches its protocol (exit 1 if not)",
    )
    for command in (record, show):
        command.add_argument(
            "--experiment",
            metavar="MODULE",
            help="the run's experiment, if it is not registered (a dotted module path you "
            "trust; by default only registered experiments are imported)",
        )
    return parser


def _error(message: str, code: int = USAGE_ERROR) -> int:
    print(f"statrl: error: {message}", file=sys.stderr)
    return code


def _warn(warnings: Sequence[str]) -> None:
    for warning in warnings:
        print(f"statrl: warning: {warning}", file=sys.stderr)


def _list(args: argparse.Namespace) -> int:
    from statrl_drake import experiments

    rows = []
    for name in experiments.names():
        try:
            module = experiments.load(name)
        except Exception as error:  # noqa: BLE001 - `list` must survive a broken or missing module
            print(f"statrl: skipping {name}: {type(error).__name__}: {error}", file=sys.stderr)
            continue
        rows.append((name, str(getattr(module, "REPRODUCES", "(REPRODUCES not given)"))))
    width = max((len(name) for name, _ in rows), default=0)
    for name, reproduces in rows:
        print(f"{name:<{width}}  {reproduces}")
    return 0


def _run(args: argparse.Namespace) -> int:
    from statrl_drake import backends, experiments, runner
    from statrl_drake.experiments import variants

    try:  # checked here, made by run_experiment (one trial with --workers W runs serially)
        backends.make_backend(args.backend, args.workers, args.address)
    except ValueError as error:
        text = str(error).replace("workers sets", "--workers sets")
        return _error(text.replace("address is", "--address is"))

    try:
        module = runner.load_experiment(args.name)
    except (experiments.UnknownExperimentError, experiments.ExperimentNotAvailableError) as error:
        return _error(str(error).strip("'\""))
    except runner.ExperimentProtocolError as error:
        return _error(str(error))
    overrides = {}
    for item in args.set:
        key, sep, value = item.partition("=")
        if not sep or not key.strip():
            return _error(f"--set needs FIELD=VALUE, got {item!r}")
        overrides[key.strip()] = value.strip()
    name = runner.experiment_name(module)
    out_dir = args.out or pathlib.Path("runs") / (f"{name}-quick" if args.quick else name)
    try:
        with _sigterm_as_interrupt():
            result = runner.run_experiment(
                module,
                out_dir=out_dir,
                n_trials=args.trials,
                root_seed=args.seed,
                workers=args.workers,
                backend=args.backend,
                address=args.address,
                quick=args.quick,
                progress=not args.no_progress,
                fresh=args.fresh,
                overrides=overrides,
            )
    except (
        runner.ResumeMismatchError,
        runner.RunLockedError,
        runner.TrialsFileError,
        runner.OutputDirError,
        runner.ConfigError,
        backends.BackendError,
    ) as error:
        text = str(error).replace("fresh=True (--fresh)", "--fresh")
        return _error(text.replace("out_dir (--out)", "--out"))
    except runner.TrialError as error:
        return _error(str(error), TRIAL_FAILED)
    except KeyboardInterrupt as error:
        terminated = isinstance(error, _Terminated) or _SIGTERM_SEEN.is_set()
        print(
            f"\nstatrl: {'terminated (SIGTERM)' if terminated else 'interrupted'}; finished "
            f"trials are kept in {out_dir}, rerun to resume",
            file=sys.stderr,
        )
        return TERMINATED if terminated else INTERRUPTED
    if args.no_progress:
        print(runner.format_report(result))
    for line in variants.closing_lines(name, overrides):
        print(line)
    return 0


def _record(args: argparse.Namespace) -> int:
    from statrl_drake import runs

    try:
        run = runs.load_run(args.run_dir, args.experiment)
        _warn(run.warnings)
        paths = runs.record_trial(run, args.trial, args.out)
    except (runs.RunDirError, runs.NoRecordHookError) as error:
        return _error(str(error))
    except OSError as error:
        return _error(f"cannot write the recording: {error}")
    for path in paths:
        print(f"recording: {path}")
    return 0


def _show(args: argparse.Namespace) -> int:
    from statrl_drake import runs

    try:
        run = runs.load_run(args.run_dir, args.experiment)
    except runs.RunDirError as error:
        return _error(str(error))
    _warn(run.warnings)
    if run.summary is None:
        finished = f"{len(run.trials)} of {run.config.n_trials} trials finished"
        return _error(f"{args.run_dir} has no summary.json yet ({finished}); rerun to finish it")
    print(runs.format_summary(run.summary))
    return 0


def _report(args: argparse.Namespace) -> int:
    from statrl_drake import report

    results = args.results if args.results is not None else report.default_results_dir()
    if not results.is_dir():
        return _error(f"--results {results} is not a directory of stored results")
    try:
        checks = report.check_results(results)
        if args.check:
            print(report.format_checks(checks))
            return TRIAL_FAILED if any(check.problem for check in checks) else 0
        html_path, md_path = report.build_report(results, args.out)
    except ValueError as error:  # a damaged manifest
        return _error(str(error))
    except OSError as error:
        return _error(f"cannot write the report into {args.out}: {error}")
    stale = [check for check in checks if check.problem]
    if stale:
        _warn([f"{c.name} is {c.status}: {c.details}" for c in stale])
    print(f"report: {html_path}\n        {md_path}")
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    """Run ``statrl`` with the given arguments (default: ``sys.argv[1:]``).

    Returns
    -------
    int
        The exit code: 0 success, 1 a trial failed, 2 bad usage or input, 130 interrupted,
        143 terminated.
    """
    os.environ.setdefault("MPLBACKEND", "Agg")  # figures are files; never open a window
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
    except SystemExit as exit_:
        return exit_.code if isinstance(exit_.code, int) else USAGE_ERROR
    try:
        code = args.handler(args)
        sys.stdout.flush()  # here, not at exit, so that a reader that has gone is seen
        return code
    except BrokenPipeError:
        return _reader_gone()


def _reader_gone() -> int:
    """The reader of stdout has gone (``statrl list | head -1``): end quietly, as a tool
    killed by SIGPIPE does, instead of a traceback; stdout is pointed at /dev/null so that
    flushing it at exit raises nothing either."""
    with contextlib.suppress(OSError, ValueError):
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        os.close(devnull)
    return BROKEN_PIPE


if __name__ == "__main__":
    sys.exit(main())
