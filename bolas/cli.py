"""The `bolas` command line: one program, one subcommand group per package.

Each package owns its commands in its own ``cli.py`` with a function::

    register(top: SubParsers, bench: SubParsers) -> None

``top`` takes the package's groups (``bolas fsw …``), ``bench`` its benchmarks
(``bolas bench NAME``). A leaf command sets ``handler=fn`` with ``set_defaults``;
``fn(args) -> dict | None`` returns its results as plain JSON-able data and imports
heavy modules lazily, so ``bolas --help`` and the flight commands need only the core
dependencies.

This module adds the options every leaf command shares and renders the result:
``--json`` (the result goes to stdout as JSON and nothing else does; without it, as
readable text), ``-v``/``--verbose`` (repeatable), ``-q``/``--quiet`` (warnings only, no
progress: handlers read ``args.quiet``) and ``--log-level``; ``bolas --version``.
Messages go through stdlib ``logging`` to stderr; a command with an output folder
(``--out DIR``) also logs everything (DEBUG) to ``DIR/bolas.log``. The handlers live as
long as the command: ``main`` removes and closes them when it returns, and the stderr
one writes to the ``sys.stderr`` of the moment, so commands run in-process leave no
handler behind. stdout is line-buffered, so a pipe or a log file sees each line as it is
written; a closed pipe (``bolas … | head``) ends the command quietly. ``bolas completion
bash|zsh|tcsh`` prints a shell completion script (shtab). Exit status (DESIGN.md): 0
success; 1 when the result says ``"ok": false`` (a run that failed what it checked); 2
bad input — a handler raises ``ValueError`` (pydantic's ``ValidationError`` is one) or
``FileNotFoundError`` with a message naming the field and the value.
"""

from __future__ import annotations

import argparse
import contextlib
import importlib
import json
import logging
import math
import os
import sqlite3
import sys
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

LOG_LEVELS = ("DEBUG", "INFO", "WARNING", "ERROR")
LOG_FILE = "bolas.log"

#: Package command modules, in the order their groups appear in ``--help``.
COMMAND_MODULES: tuple[str, ...] = (
    "fsw.cli",
    "sim.cli",
    "sim.deorbit.cli",
    "sim.sitl.cli",
    "sim.bench.cli",
    "sim.campaign.cli",
    "ground.cli",
)

#: Libraries that only an extra installs, and the extra that brings each.
EXTRA_OF_LIBRARY: dict[str, str] = {
    "scipy": "sim",
    "numba": "sim",
    "matplotlib": "sim",
    "pymsis": "sim",
    "PIL": "sim",
    "tqdm": "sim",
    "mujoco": "bench",
    "Basilisk": "bench",
    "coal": "dev",
    "shtab": "ground",
    "plotly": "sim",
    "selenium": "dev",
    "distributed": "sim",
    "dask": "sim",
}

Handler = Callable[[argparse.Namespace], "dict[str, Any] | None"]


def build_parser() -> argparse.ArgumentParser:
    """The whole command tree, with every package's commands registered."""
    parser = argparse.ArgumentParser(
        prog="bolas",
        description="Bolas: flight software and plant simulation for tethered CubeSat swarms.",
    )
    parser.add_argument("--version", action="version", version=f"bolas {version()}",
                        help="print the version and exit")  # fmt: skip
    top = parser.add_subparsers(dest="group", metavar="COMMAND")
    bench_parser = top.add_parser("bench", help="benchmarks: run time against error, peers")
    bench = bench_parser.add_subparsers(dest="bench", metavar="BENCHMARK")
    for module_name in COMMAND_MODULES:
        try:
            module = importlib.import_module(module_name)
        except ModuleNotFoundError as error:
            if error.name is not None and module_name.startswith(error.name):
                continue  # that package has no commands yet
            raise
        module.register(top, bench)
    bench_all = bench.add_parser("all", help="run every registered benchmark")
    bench_all.add_argument("--out", default=None, help="folder for plots and JSON")
    bench_all.set_defaults(handler=_make_bench_all(bench))
    completion = top.add_parser("completion", help="print a shell completion script")
    completion.add_argument("shell", choices=("bash", "zsh", "tcsh"), help="the shell")
    completion.set_defaults(handler=_completion(parser))
    _add_json_flags(parser)
    return parser


def version() -> str:
    """The installed distribution's version (the source tree's when not installed)."""
    from importlib import metadata

    try:
        return metadata.version("bolas")
    except metadata.PackageNotFoundError:
        return "0+unknown"


def _completion(parser: argparse.ArgumentParser) -> Handler:
    def run(args: argparse.Namespace) -> None:
        import shtab

        sys.stdout.write(shtab.complete(parser, shell=args.shell))

    return run


def _make_bench_all(bench: argparse._SubParsersAction) -> Handler:
    def run_all(args: argparse.Namespace) -> dict[str, Any]:
        results: dict[str, Any] = {}
        for name, sub in bench.choices.items():
            if name == "all":
                continue
            sub_args = sub.parse_args(["--out", args.out] if args.out and _has_out(sub) else [])
            sub_args.json = True
            print(f"bench {name} …", file=sys.stderr, flush=True)
            results[name] = sub_args.handler(sub_args)
        return results

    return run_all


def _has_out(parser: argparse.ArgumentParser) -> bool:
    return any("--out" in action.option_strings for action in parser._actions)


def _add_json_flags(parser: argparse.ArgumentParser) -> None:
    """Give every leaf command ``--json`` and the logging options (uniform by
    construction: one name per flag across groups)."""
    subactions = [a for a in parser._actions if isinstance(a, argparse._SubParsersAction)]
    if not subactions:
        have = {o for a in parser._actions for o in a.option_strings}
        if "--json" not in have:
            parser.add_argument(
                "--json", action="store_true", help="machine-readable results on stdout"
            )
        if "--verbose" not in have:
            parser.add_argument("-v", "--verbose", action="count", default=0,
                                help="more messages on stderr (-vv: debug)")  # fmt: skip
        if "--quiet" not in have:
            parser.add_argument("-q", "--quiet", action="store_true",
                                help="warnings and errors only; no progress")  # fmt: skip
        if "--log-level" not in have:
            parser.add_argument("--log-level", choices=LOG_LEVELS, default=None,
                                help="stderr log level (overrides -v / -q)")  # fmt: skip
        return
    for action in subactions:
        for child in set(action.choices.values()):
            _add_json_flags(child)


def _to_jsonable(value: Any) -> Any:
    """Plain JSON data from results that may hold numpy scalars/arrays or non-finite floats."""
    if isinstance(value, dict):
        return {str(k): _to_jsonable(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_to_jsonable(v) for v in value]
    if hasattr(value, "tolist"):  # numpy scalar or array
        return _to_jsonable(value.tolist())
    if isinstance(value, float) and not math.isfinite(value):
        return None if math.isnan(value) else ("inf" if value > 0 else "-inf")
    return value


def render_text(result: Any, indent: int = 0) -> str:
    """Readable rendering: ``key: value`` lines, lists of dicts as aligned tables."""
    pad = "  " * indent
    if isinstance(result, dict):
        lines = []
        for key, value in result.items():
            if isinstance(value, dict | list) and value:
                lines.append(f"{pad}{key}:")
                lines.append(render_text(value, indent + 1))
            else:
                lines.append(f"{pad}{key}: {_fmt(value)}")
        return "\n".join(lines)
    if isinstance(result, list) and result and all(isinstance(r, dict) for r in result):
        columns = list(dict.fromkeys(k for row in result for k in row))
        cells = [[_fmt(row.get(c, "")) for c in columns] for row in result]
        widths = [max(len(c), *(len(r[i]) for r in cells)) for i, c in enumerate(columns)]
        header = pad + "  ".join(c.rjust(w) for c, w in zip(columns, widths, strict=True))
        body = [pad + "  ".join(v.rjust(w) for v, w in zip(r, widths, strict=True)) for r in cells]
        return "\n".join([header, *body])
    if isinstance(result, list):
        return "\n".join(f"{pad}- {_fmt(v)}" for v in result)
    return f"{pad}{_fmt(result)}"


def _fmt(value: Any) -> str:
    if isinstance(value, float):
        return f"{value:.6g}"
    return str(value)


class _FolderLog(logging.FileHandler):
    """A log file whose folder and file appear with the first record (bad input, which
    is refused before anything is logged, leaves no folder behind)."""

    def __init__(self, path: Path) -> None:
        super().__init__(path, mode="w", encoding="utf-8", delay=True)

    def emit(self, record: logging.LogRecord) -> None:
        if self.stream is None:
            try:
                Path(self.baseFilename).parent.mkdir(parents=True, exist_ok=True)
            except OSError:
                return
        super().emit(record)


class _Stderr(logging.StreamHandler):
    """A handler that writes to whatever ``sys.stderr`` is when a record comes (a test's
    captured stream, since closed, is never kept)."""

    @property
    def stream(self) -> Any:
        return sys.stderr

    @stream.setter
    def stream(self, _value: Any) -> None:  # StreamHandler.__init__ / setStream
        pass


#: the root logger's level before the first ``setup_logging`` (restored on teardown)
_root_level: list[int] = []


def teardown_logging() -> None:
    """Remove and close the handlers ``setup_logging`` added (the log file complete on
    disk) and give the root logger its level back: a command run in-process (as the
    tests do) leaves no handler behind."""
    root = logging.getLogger()
    for h in list(root.handlers):
        if getattr(h, "_bolas", False):
            root.removeHandler(h)
            h.close()
    if _root_level:
        root.setLevel(_root_level.pop())


def setup_logging(args: argparse.Namespace) -> Path | None:
    """stderr at the level ``-v``/``-q``/``--log-level`` ask for (default INFO); with an
    output folder, ``DIR/bolas.log`` at DEBUG. Returns the log file, if any. The handlers
    stay until ``teardown_logging`` (``main`` calls it when the command returns)."""
    level = args.log_level or (
        "WARNING" if args.quiet else ("DEBUG" if args.verbose >= 2 else "INFO")
    )
    teardown_logging()
    root = logging.getLogger()
    _root_level.append(root.level)
    console = _Stderr()
    fmt = "%(levelname)s %(name)s: %(message)s" if args.verbose else "%(message)s"
    console.setFormatter(logging.Formatter(fmt))
    console.setLevel(level)
    console._bolas = True  # type: ignore[attr-defined]
    root.addHandler(console)
    root.setLevel(logging.DEBUG)
    for noisy in ("numba", "matplotlib", "PIL", "distributed", "asyncio", "can"):
        logging.getLogger(noisy).setLevel(logging.WARNING)
    out = getattr(args, "out", None)
    if not isinstance(out, str) or Path(out).suffix:
        return None  # no output folder (or --out names a file)
    folder = Path(out)
    handler = _FolderLog(folder / LOG_FILE)
    handler.setFormatter(logging.Formatter("%(asctime)s %(levelname)s %(name)s: %(message)s"))
    handler.setLevel(logging.DEBUG)
    handler._bolas = True  # type: ignore[attr-defined]
    root.addHandler(handler)
    return folder / LOG_FILE


def main(argv: Sequence[str] | None = None) -> int:
    """Run one ``bolas`` command (see the module docstring); returns the exit status."""
    try:
        return _main(argv)
    except BrokenPipeError:
        return _closed_pipe()
    finally:
        teardown_logging()


def _main(argv: Sequence[str] | None) -> int:
    if hasattr(sys.stdout, "reconfigure"):
        sys.stdout.reconfigure(line_buffering=True)
    parser = build_parser()
    args = parser.parse_args(argv)
    handler: Handler | None = getattr(args, "handler", None)
    if handler is None:
        parser.print_help()
        return 0 if args.group is None else 2
    try:
        setup_logging(args)
        result = handler(args)
    except ModuleNotFoundError as error:
        extra = EXTRA_OF_LIBRARY.get((error.name or "").split(".")[0])
        if extra is None:
            raise
        print(
            f"bolas: error: this command needs '{error.name}', from the '{extra}' extra: "
            f"pip install 'bolas[{extra}]'",
            file=sys.stderr,
        )
        return 2
    except (ValueError, OSError, RecursionError, sqlite3.DatabaseError) as error:
        if isinstance(error, BrokenPipeError):
            return _closed_pipe()
        print(f"bolas: error: {_describe(error, argv)}", file=sys.stderr)
        return 2
    if result is None:
        return 0
    data = _to_jsonable(result)
    try:
        if getattr(args, "json", False):
            json.dump(data, sys.stdout, indent=2)
            sys.stdout.write("\n")
        else:
            print(render_text(data))
        sys.stdout.flush()
    except BrokenPipeError:
        return _closed_pipe()
    return 1 if isinstance(data, dict) and data.get("ok") is False else 0


def _describe(error: BaseException, argv: Sequence[str] | None) -> str:
    """The message for a bad input: the file and the reason for OS errors; for errors
    that lost track of their file (not UTF-8, not a database, nested too deeply) the
    files named on the command line; else the error's own text (field and value)."""
    if isinstance(error, OSError) and error.filename is not None:
        return f"{error.filename!s}: {error.strerror or error}"
    files = [a for a in (sys.argv[1:] if argv is None else argv) if os.path.isfile(a)]
    where = ", ".join(files) or "input"
    if isinstance(error, RecursionError):
        return f"{where}: nested too deeply to read"
    if isinstance(error, sqlite3.DatabaseError):
        return f"{where}: not a readable Bolas archive ({error})"
    if isinstance(error, UnicodeDecodeError):
        return f"{where}: not UTF-8 text ({error.reason} at byte {error.start})"
    return str(error)


def _closed_pipe() -> int:
    """The reader went away (``bolas … | head``): stop quietly, exit 0 (the reader chose
    to stop; nothing failed), no traceback and no second error when stdout is flushed at
    exit."""
    with contextlib.suppress(OSError):
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
