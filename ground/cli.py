"""``bolas ground …``: operator commands (keys, commanding, archive queries, XTCE, procedures).

Files the commands read:

* the dictionary: ``--dictionary PATH`` or ``$BOLAS_DICTIONARY`` (JSON written by
  ``bolas fsw dictionary --json``);
* keys: ``--key-file PATH`` or the environment (``BOLAS_KEY_<m>`` hex,
  ``BOLAS_KEY_FILE_<m>``, ``BOLAS_KEY_DIR``), see :mod:`drivers.ccsds.keys`;
* the telecommand sequence state: ``--seq-file PATH`` or ``$BOLAS_GROUND_STATE`` or
  ``~/.local/state/bolas/tc_sequence.json``;
* the archive: ``--archive PATH`` (SQLite, see :mod:`ground.archive`).
"""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path
from typing import Any

DEFAULT_SEQ_FILE = "~/.local/state/bolas/tc_sequence.json"
ARCHIVE_HELP = "telemetry archive (SQLite; the SITL writes OUT/telemetry.sqlite)"
DICTIONARY_HELP = "flight dictionary JSON (default $BOLAS_DICTIONARY)"
MODULE_HELP = "module number (1, 2, 3)"
MODULE_FILTER_HELP = "only this module (default: all)"
SINCE_HELP = "only from this on-board time t_s, s"


def register(top: Any, bench: Any) -> None:
    ground = top.add_parser("ground", help="ground segment: commanding, archive, XTCE")
    sub = ground.add_subparsers(dest="ground_command", metavar="COMMAND")

    p = sub.add_parser("keygen", help="write new per-module HMAC keys (mode 0600)")
    p.add_argument("--out", required=True, help="folder for module_<m>.key (outside git)")
    p.add_argument("--modules", type=int, nargs="+", default=[1, 2, 3],
                   help="module numbers to write keys for (default 1 2 3)")  # fmt: skip
    p.add_argument("--force", action="store_true", help="replace existing key files")
    p.set_defaults(handler=_keygen)

    p = sub.add_parser("send", help="validate, authenticate and send one telecommand")
    p.add_argument("module", type=int, help="destination module (1, 2, 3)")
    p.add_argument("command", help="command name from the dictionary, or 'ping'")
    p.add_argument("args", nargs="*", help="arguments: name=value or positional")
    p.add_argument("--dictionary", default=None, help="flight dictionary JSON")
    p.add_argument("--key-file", default=None, help="the module's key file")
    p.add_argument("--seq-file", default=None, help="telecommand sequence state (JSON)")
    p.add_argument(
        "--link",
        default=None,
        help="where the frame goes: a pyserial URL (/dev/ttyUSB0, socket://h:p, "
        "loop://) or file:PATH (appends)",
    )
    p.add_argument("--baud", type=int, default=9600, help="serial link bit rate (default 9600)")
    p.add_argument("--arm", action="store_true", help="send the arm of a critical command")
    p.add_argument(
        "--dry-run",
        action="store_true",
        help="print the frame as hex; send nothing and use no sequence number",
    )
    p.set_defaults(handler=_send)

    p = sub.add_parser(
        "rekey",
        help="change a module's link key: --arm, then send, then --install after LINK_REKEYED",
    )
    p.add_argument("module", type=int, help=MODULE_HELP)
    p.add_argument(
        "--new-key",
        required=True,
        metavar="PATH",
        help="the new key file (--arm writes a fresh one, mode 0600, if absent)",
    )
    p.add_argument(
        "--arm", action="store_true", help="step 1: send the arm of comms.REKEY for this new key"
    )
    p.add_argument(
        "--install",
        action="store_true",
        help="step 3, once the module reported comms.LINK_REKEYED: the new key "
        "replaces the module's key file (atomic, 0600) and its sequence numbers "
        "restart at 1; nothing is sent",
    )
    p.add_argument(
        "--archive",
        default=None,
        help="--install: archive that must hold the module's LINK_REKEYED event",
    )
    _uplink_options(p)
    p.set_defaults(handler=_rekey)

    p = sub.add_parser("resync", help="unlock a module's link: comms.RESYNC with its boot's nonce")
    p.add_argument("module", type=int, help=MODULE_HELP)
    p.add_argument(
        "--nonce",
        type=int,
        default=None,
        help="the nonce of the module's comms.LINK_RESYNC_REQUIRED event",
    )
    p.add_argument(
        "--archive",
        default=None,
        help="take the nonce from the module's last LINK_RESYNC_REQUIRED there",
    )
    _uplink_options(p)
    p.set_defaults(handler=_resync)

    p = sub.add_parser("ingest", help="archive a received downlink byte stream (KISS)")
    p.add_argument("input", help="file holding the bytes received from the radio")
    p.add_argument("--module", type=int, required=True, help=MODULE_HELP)
    p.add_argument("--archive", required=True, help=ARCHIVE_HELP)
    p.add_argument("--dictionary", default=None, help=DICTIONARY_HELP)
    p.add_argument("--rx-t", type=float, default=0.0, help="receive time stamp, s")
    p.set_defaults(handler=_ingest)

    p = sub.add_parser("tlm", help="samples of one telemetry channel from the archive")
    p.add_argument("channel", help="channel name, e.g. power.SOC (see: bolas ground channels)")
    p.add_argument("--archive", required=True, help=ARCHIVE_HELP)
    p.add_argument("--module", type=int, default=None, help=MODULE_FILTER_HELP)
    p.add_argument("--since", type=float, default=None, help="on-board t_s from, s")
    p.add_argument("--limit", type=int, default=50, help="last N samples (0: all)")
    p.add_argument(
        "--follow", action="store_true", help="then print new samples as JSON lines as they arrive"
    )
    p.add_argument("--interval", type=float, default=0.5, help="--follow: poll period, s")
    p.add_argument("--max-samples", type=int, default=0, help="--follow: stop after N (0: never)")
    p.set_defaults(handler=_tlm)

    p = sub.add_parser("events", help="event reports from the archive")
    p.add_argument("--archive", required=True, help=ARCHIVE_HELP)
    p.add_argument("--module", type=int, default=None, help=MODULE_FILTER_HELP)
    p.add_argument("--since", type=float, default=None, help=SINCE_HELP)
    p.set_defaults(handler=_events)

    p = sub.add_parser("gaps", help="sequence-count gaps recorded in the archive")
    p.add_argument("--archive", required=True, help=ARCHIVE_HELP)
    p.add_argument("--module", type=int, default=None, help=MODULE_FILTER_HELP)
    p.set_defaults(handler=_gaps)

    p = sub.add_parser("plot", help="plot telemetry channels to a PNG (vectors per component)")
    p.add_argument("channels", nargs="+", help="channel names (see: bolas ground channels)")
    p.add_argument("--archive", required=True, help=ARCHIVE_HELP)
    p.add_argument("--out", required=True, help="PNG file to write")
    p.add_argument("--module", type=int, default=None, help=MODULE_FILTER_HELP)
    p.add_argument("--since", type=float, default=None, help=SINCE_HELP)
    p.set_defaults(handler=_plot)

    p = sub.add_parser("channels", help="list the archived telemetry channels")
    p.add_argument("--archive", required=True, help=ARCHIVE_HELP)
    p.add_argument("--module", type=int, default=None, help=MODULE_FILTER_HELP)
    p.set_defaults(handler=_channels)

    p = sub.add_parser("export", help="export archived samples")
    p.add_argument("--csv", required=True, help="output CSV path")
    p.add_argument("--archive", required=True, help=ARCHIVE_HELP)
    p.add_argument("--channel", action="append", default=None, help="only these channels")
    p.set_defaults(handler=_export)

    p = sub.add_parser("xtce", help="export the dictionary as XTCE XML")
    p.add_argument("--dictionary", default=None, help=DICTIONARY_HELP)
    p.add_argument("--out", required=True, help="XTCE XML file to write")
    p.add_argument("--system", default="Bolas", help="XTCE space system name (default Bolas)")
    p.set_defaults(handler=_xtce)

    p = sub.add_parser(
        "yamcs", help="write a Yamcs instance (MDB from the dictionary) and start it"
    )
    p.add_argument("--out", required=True, help="folder for etc/, mdb/, data/ and the log")
    p.add_argument("--dictionary", default=None, help=DICTIONARY_HELP)
    p.add_argument("--modules", type=int, default=3, help="modules in the MDB (1..64)")
    p.add_argument("--http-port", type=int, default=8090, help="Yamcs web UI and API port")
    p.add_argument("--tm-port", type=int, default=10015, help="TCP TM data link (loopback)")
    p.add_argument("--tc-port", type=int, default=10025, help="UDP TC data link (loopback)")
    p.add_argument("--no-start", action="store_true", help="write the configuration only")
    p.set_defaults(handler=_yamcs)

    b = bench.add_parser("ground", help="packet layer, acceptor and archive costs; link capacity")
    b.add_argument("--n", type=int, default=2000, help="iterations per timed batch")
    b.add_argument("--out", default=None, help="folder for the JSON result")
    b.set_defaults(handler=_bench)

    p = sub.add_parser("map", help="a downlinked map file: summary, point cloud and mesh PLY")
    p.add_argument("input", help="map file (*.bmap) or the folder the CFDP receiver fills")
    p.add_argument("--out", default=None, help="folder for the PLY files (default: beside it)")
    p.set_defaults(handler=_map)

    p = sub.add_parser("procedure", help="validate an operator procedure (TOML)")
    p.add_argument("file", help="procedure TOML file")
    p.add_argument("--dictionary", default=None, help="also check names and arguments")
    p.set_defaults(handler=_procedure)


# ------------------------------------------------------------------ helpers
def _uplink_options(p: Any) -> None:
    """The options of every command that builds a telecommand (as ``send`` has them)."""
    p.add_argument("--dictionary", default=None, help=DICTIONARY_HELP)
    p.add_argument("--key-file", default=None, help="the module's (current) key file")
    p.add_argument("--seq-file", default=None, help="telecommand sequence state (JSON)")
    p.add_argument(
        "--link", default=None, help="where the frame goes: a pyserial URL or file:PATH (appends)"
    )
    p.add_argument("--baud", type=int, default=9600, help="serial link bit rate (default 9600)")
    p.add_argument(
        "--dry-run",
        action="store_true",
        help="print the frame as hex; send nothing and use no sequence number",
    )


def _sequences(args: argparse.Namespace) -> Any:
    """The ground's sequence store (``--seq-file``, ``$BOLAS_GROUND_STATE`` or the default);
    detached (no number used) for ``--dry-run``."""
    from ground.station import SequenceStore

    seq_path = args.seq_file or os.environ.get("BOLAS_GROUND_STATE") or DEFAULT_SEQ_FILE
    sequences = SequenceStore(Path(seq_path).expanduser())
    return sequences.detached() if args.dry_run else sequences


def _uplink_result(args: argparse.Namespace, uplink: Any) -> dict[str, Any]:
    """What ``send`` reports for one built frame; sends it unless ``--dry-run``."""
    result: dict[str, Any] = {
        "ok": True,
        "module": uplink.module,
        "kind": uplink.kind,
        "command": uplink.command,
        "args": [v for _, v in uplink.args],
        "sequence_number": uplink.sequence_number,
        "frame_bytes": len(uplink.frame),
        "airtime_s_at_9600": len(uplink.frame) * 8 / 9600,
        "frame_hex": uplink.frame.hex(),
    }
    if not args.dry_run:
        result["sent_to"] = _write_link(args.link, uplink.frame, args.baud)
    return result


def _dictionary(path: str | None) -> Any:
    from ground.dictionary import Dictionary

    path = path or os.environ.get("BOLAS_DICTIONARY")
    if not path:
        raise ValueError(
            "--dictionary: no dictionary given; pass --dictionary PATH or set BOLAS_DICTIONARY "
            "(write one with: bolas fsw dictionary --json > dictionary.json)"
        )
    return Dictionary.load(path)


def _archive(path: str, must_exist: bool = True) -> Any:
    """The archive: read-only for the read commands (``must_exist``), else for writing."""
    from ground.archive import Archive

    if must_exist and not Path(path).is_file():
        raise FileNotFoundError(f"--archive: {path!r} does not exist")
    return Archive(path, read_only=must_exist)


def _write_link(url: str, frame: bytes, baud: int) -> str:
    if url.startswith("file:"):
        path = Path(url[5:])
        with open(path, "ab") as handle:
            handle.write(frame)
        return str(path)
    import serial

    try:
        port = serial.serial_for_url(url, baudrate=baud, timeout=1.0, write_timeout=5.0)
    except (serial.SerialException, ValueError) as error:
        raise ValueError(f"--link {url!r}: {error}") from None
    try:
        port.write(frame)
        port.flush()
    finally:
        port.close()
    return url


# ------------------------------------------------------------------ handlers
def _keygen(args: argparse.Namespace) -> dict[str, Any]:
    from drivers.ccsds.keys import generate_key, key_file_name, write_key_file

    out = Path(args.out).expanduser()
    out.mkdir(parents=True, exist_ok=True)
    os.chmod(out, 0o700)
    written = []
    for m in args.modules:
        if not 1 <= m <= 2046:
            raise ValueError(f"--modules: {m} is not a module number 1..2046")
        path = write_key_file(out / key_file_name(m), generate_key(), overwrite=args.force)
        written.append(str(path))
    return {
        "ok": True,
        "written": written,
        "install": f"export BOLAS_KEY_DIR={out}  (ground); copy module_<m>.key to module m",
    }


def _send(args: argparse.Namespace) -> dict[str, Any]:
    from drivers.ccsds.keys import load_key
    from ground.dictionary import Dictionary
    from ground.station import GroundStation

    if not args.dry_run and not args.link:
        raise ValueError("--link: no link given; pass --link URL or --dry-run")
    if args.command.lower() == "ping":
        dictionary = Dictionary([], [])
    else:
        dictionary = _dictionary(args.dictionary)
    key = load_key(args.module, key_file=args.key_file)
    station = GroundStation(dictionary, {args.module: key}, sequences=_sequences(args))
    if args.command.lower() == "ping":
        if args.args:
            raise ValueError("ping takes no arguments")
        uplink = station.ping(args.module)
    else:
        uplink = station.command(args.module, args.command, args.args, arm=args.arm)
    return _uplink_result(args, uplink)


def _rekey(args: argparse.Namespace) -> dict[str, Any]:
    """The three steps of a re-key (docs/link-keys.md, "Re-keying")."""
    from drivers.ccsds.keys import (
        generate_key,
        key_file_path,
        load_key,
        read_key_file,
        write_key_file,
    )
    from ground.station import GroundStation

    if args.arm and args.install:
        raise ValueError("--arm and --install: one step at a time (arm, send, install)")
    if not args.install and not args.dry_run and not args.link:
        raise ValueError("--link: no link given; pass --link URL or --dry-run")
    new_path = Path(args.new_key).expanduser()
    try:
        old_path: Path | None = key_file_path(args.module, key_file=args.key_file)
    except ValueError:  # the key is in the environment (or nowhere: load_key says so)
        old_path = None
    if old_path is not None and new_path.resolve() == old_path.resolve():
        raise ValueError(f"--new-key {str(new_path)!r} is the module's current key file")
    if args.install:
        return _install_key(args, new_path, read_key_file(new_path))
    old = load_key(args.module, key_file=args.key_file)
    created = False
    if args.arm and not new_path.exists():
        if not args.dry_run:
            write_key_file(new_path, generate_key())
            created = True
        else:
            raise ValueError(f"--new-key {str(new_path)!r} does not exist (a dry run writes none)")
    elif not new_path.exists():
        raise FileNotFoundError(
            f"--new-key {str(new_path)!r} does not exist: send the arm first (--arm writes it)"
        )
    new = read_key_file(new_path)
    dictionary = _dictionary(args.dictionary)
    station = GroundStation(dictionary, {args.module: old}, sequences=_sequences(args))
    result = _uplink_result(args, station.rekey(args.module, new, arm=args.arm))
    result["new_key_file"] = str(new_path)
    result["new_key_written"] = created
    result["next"] = (
        f"within the arm window: bolas ground rekey {args.module} --new-key {new_path} --link …"
        if args.arm
        else f"when comms.LINK_REKEYED arrives: bolas ground rekey {args.module} "
        f"--new-key {new_path} --install --archive …"
    )
    return result


def _install_key(args: argparse.Namespace, new_path: Path, new: bytes) -> dict[str, Any]:
    """Step 3: after the module's LINK_REKEYED, the new key replaces the old key file."""
    from drivers.ccsds.keys import key_file_path, write_key_file

    if not args.archive:
        raise ValueError(
            "--install: pass --archive PATH holding the module's comms.LINK_REKEYED event "
            "(install the new key only once the module has switched to it)"
        )
    with _archive(args.archive) as archive:
        seen = archive.last_event("comms.LINK_REKEYED", args.module)
    if seen is None:
        raise ValueError(
            f"--archive {args.archive!r}: no comms.LINK_REKEYED event from module "
            f"{args.module}; keep the old key until the module reports it"
        )
    target = key_file_path(args.module, key_file=args.key_file)
    result: dict[str, Any] = {
        "ok": True, "module": args.module, "installed": str(target), "event": seen["text"],
        "sequence_restarts_at": 1, "dry_run": bool(args.dry_run),
    }  # fmt: skip
    if args.dry_run:
        return result
    write_key_file(target, new, overwrite=True)
    sequences = _sequences(args)
    sequences.restart(args.module)
    new_path.unlink()
    return result


def _resync(args: argparse.Namespace) -> dict[str, Any]:
    """``comms.RESYNC`` with the nonce given or read from the archive."""
    from drivers.ccsds.keys import load_key
    from ground.station import GroundStation

    if not args.dry_run and not args.link:
        raise ValueError("--link: no link given; pass --link URL or --dry-run")
    if (args.nonce is None) == (args.archive is None):
        raise ValueError("--nonce N or --archive PATH: give exactly one (where the nonce is)")
    nonce = args.nonce if args.nonce is not None else _archived_nonce(args.archive, args.module)
    if not 0 <= nonce < 2**63:
        raise ValueError(f"--nonce {nonce}: expected 0 .. 2^63-1")
    key = load_key(args.module, key_file=args.key_file)
    station = GroundStation(_dictionary(args.dictionary), {args.module: key},
                            sequences=_sequences(args))  # fmt: skip
    result = _uplink_result(args, station.resync(args.module, nonce))
    result["nonce"] = nonce
    return result


def _archived_nonce(path: str, module: int) -> int:
    """The nonce in module ``module``'s last ``comms.LINK_RESYNC_REQUIRED`` event."""
    import re

    with _archive(path) as archive:
        event = archive.last_event("comms.LINK_RESYNC_REQUIRED", module)
    if event is None:
        raise ValueError(
            f"--archive {path!r}: no comms.LINK_RESYNC_REQUIRED event from module {module}"
        )
    found = re.search(r"nonce=(\d+)", str(event["text"]))
    if found is None:
        raise ValueError(f"--archive {path!r}: no nonce in the event text {event['text']!r}")
    return int(found.group(1))


def _ingest(args: argparse.Namespace) -> dict[str, Any]:
    from ground.station import GroundStation

    data = Path(args.input).read_bytes() if Path(args.input).is_file() else None
    if data is None:
        raise FileNotFoundError(f"input: {args.input!r} does not exist")
    with _archive(args.archive, must_exist=False) as archive:
        station = GroundStation(_dictionary(args.dictionary), {}, archive)
        out = station.receive(args.module, args.rx_t, data)
        return {
            "ok": True,
            "frames": len(out),
            "decode": station.decode_counters(),
            "packets_in_archive": archive.count("packets"),
            "gaps_in_archive": archive.count("gaps"),
        }


def _tlm(args: argparse.Namespace) -> dict[str, Any]:
    with _archive(args.archive) as archive:
        rows = archive.samples(args.channel, module=args.module, since_s=args.since)
        if not rows and not args.follow and args.channel not in archive.channels():
            raise ValueError(
                f"channel {args.channel!r} has no samples; archived: {archive.channels()[:20]}"
            )
        shown = rows[-args.limit :] if args.limit else rows
        if args.follow:
            return _follow(archive, args)
        return {"channel": args.channel, "count": len(rows), "samples": shown}


def _follow(archive: Any, args: argparse.Namespace) -> dict[str, Any]:
    """Print every sample of the channel (those archived so far, then each new one) as a
    JSON line, until ``--max-samples`` or Ctrl-C."""
    import json
    import time

    if args.interval <= 0:
        raise ValueError(f"--interval = {args.interval}: expected > 0 s")
    printed, last = 0, 0
    try:
        while not args.max_samples or printed < args.max_samples:
            rows, last = archive.samples_after(args.channel, last, module=args.module)
            for row in rows[: (args.max_samples - printed) if args.max_samples else None]:
                print(json.dumps(row), flush=True)
                printed += 1
            if not rows:
                time.sleep(args.interval)
    except KeyboardInterrupt:
        pass
    return {"channel": args.channel, "followed": printed}


def _events(args: argparse.Namespace) -> dict[str, Any]:
    with _archive(args.archive) as archive:
        rows = archive.events(module=args.module, since_s=args.since)
        return {"count": len(rows), "events": rows}


def _gaps(args: argparse.Namespace) -> dict[str, Any]:
    with _archive(args.archive) as archive:
        gaps = archive.gaps(module=args.module)
        return {"count": len(gaps), "missing": archive.missing_total(args.module), "gaps": gaps}


def _components(rows: list[dict[str, Any]], channel: str) -> int:
    """0 for a numeric scalar channel, n for a vector of n numbers (ValueError for text
    or a mixture, which cannot be plotted)."""
    sizes = set()
    for r in rows:
        v = r["value"]
        if isinstance(v, bool | int | float) or v is None:
            sizes.add(0)
        elif isinstance(v, list) and all(isinstance(x, int | float) or x is None for x in v):
            sizes.add(len(v))
        else:
            raise ValueError(f"channel {channel!r}: value {v!r} is not a number or a vector")
    if len(sizes) != 1:
        raise ValueError(f"channel {channel!r}: samples of different sizes {sorted(sizes)}")
    return sizes.pop()


def _plot(args: argparse.Namespace) -> dict[str, Any]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    with _archive(args.archive) as archive:
        series = {
            c: archive.samples(c, module=args.module, since_s=args.since) for c in args.channels
        }
    empty = [c for c, rows in series.items() if not rows]
    if empty:
        raise ValueError(f"channels {empty} have no samples in {args.archive!r}")
    widths = {c: _components(rows, c) for c, rows in series.items()}
    fig, axes = plt.subplots(
        len(series), 1, sharex=True, figsize=(8, 2.5 * len(series)), squeeze=False
    )
    for ax, (channel, rows) in zip(axes[:, 0], series.items(), strict=True):
        n = widths[channel]
        for module in sorted({r["module"] for r in rows}):
            mine = [r for r in rows if r["module"] == module]
            t = [r["t_s"] for r in mine]
            for i in range(max(n, 1)):
                y = [float("nan") if (v := (r["value"][i] if n else r["value"])) is None
                     else float(v) for r in mine]  # fmt: skip
                label = f"module {module}" + (f" [{i}]" if n else "")
                ax.plot(t, y, ".-", ms=3, label=label)
        units = rows[0]["units"]
        ax.set_ylabel(f"{channel}" + (f" [{units}]" if units else ""))
        ax.grid(True, alpha=0.3)
        ax.legend(loc="best", fontsize=8)
    axes[0, 0].set_title(f"{args.archive}: {', '.join(series)}", fontsize=9)
    axes[-1, 0].set_xlabel("on-board time t_s [s]")
    fig.tight_layout()
    fig.savefig(args.out, dpi=110)
    plt.close(fig)
    return {
        "ok": True,
        "out": args.out,
        "samples": {c: len(r) for c, r in series.items()},
        "components": {c: max(n, 1) for c, n in widths.items()},
    }


def _channels(args: argparse.Namespace) -> dict[str, Any]:
    """Every archived channel: units, kind (number, vector[n], text), samples, modules."""
    table = []
    with _archive(args.archive) as archive:
        for name in archive.channels():
            rows = archive.samples(name, module=args.module)
            if not rows:
                continue
            try:
                n = _components(rows, name)
                kind = f"vector[{n}]" if n else "number"
            except ValueError:
                kind = "text"
            table.append({
                "channel": name, "units": rows[0]["units"] or "", "kind": kind,
                "samples": len(rows), "modules": ",".join(str(m) for m in
                                                         sorted({r["module"] for r in rows})),
                "t_first_s": rows[0]["t_s"], "t_last_s": rows[-1]["t_s"],
            })  # fmt: skip
    return {"archive": args.archive, "count": len(table), "channels": table}


def _export(args: argparse.Namespace) -> dict[str, Any]:
    with _archive(args.archive) as archive:
        n = archive.export_csv(args.csv, args.channel)
    return {"ok": True, "csv": args.csv, "rows": n}


def _xtce(args: argparse.Namespace) -> dict[str, Any]:
    from ground.xtce import write_xtce

    dictionary = _dictionary(args.dictionary)
    path = write_xtce(dictionary, args.out, args.system)
    return {"ok": True, "out": str(path), **dictionary.summary()}


def _yamcs(args: argparse.Namespace) -> dict[str, Any]:
    """Write the instance; unless ``--no-start``, run Yamcs until it stops or Ctrl-C."""
    import time

    from ground.yamcs.instance import Ports, start_yamcs, write_instance
    from ground.yamcs.link import YamcsEndpoint, check_reachable

    for name in ("http_port", "tm_port", "tc_port"):
        if not 1 <= getattr(args, name) <= 65535:
            raise ValueError(f"--{name.replace('_', '-')} {getattr(args, name)}: expected 1..65535")
    if not 1 <= args.modules <= 64:
        raise ValueError(f"--modules {args.modules}: expected 1..64")
    ports = Ports(args.http_port, args.tm_port, args.tc_port)
    root = write_instance(args.out, _dictionary(args.dictionary), modules=args.modules, ports=ports)
    result: dict[str, Any] = {
        "ok": True,
        "config": str(root),
        "url": f"http://127.0.0.1:{ports.http}",
    }
    if args.no_start:
        return result
    proc = start_yamcs(root)
    print(f"Yamcs starting (log {root / 'yamcs.log'}); Ctrl-C stops it", file=sys.stderr)
    endpoint = YamcsEndpoint(result["url"], ports.tm_tcp)
    try:
        while proc.poll() is None:
            time.sleep(1.0)
            if not result.get("ready"):
                try:
                    check_reachable(endpoint, timeout_s=1.0)
                    result["ready"] = True
                    print(f"Yamcs ready at {endpoint.url}", file=sys.stderr)
                except ValueError:
                    pass
    except KeyboardInterrupt:
        proc.terminate()
        proc.wait(timeout=60)
    result["exit_code"] = proc.returncode
    return result


def _map(args: argparse.Namespace) -> dict[str, Any]:
    from ground.map_product import map_product

    return map_product(Path(args.input), None if args.out is None else Path(args.out))


def _procedure(args: argparse.Namespace) -> dict[str, Any]:
    from ground.procedures import check_procedure, load_procedure

    proc = load_procedure(args.file)
    problems = check_procedure(proc, _dictionary(args.dictionary)) if args.dictionary else []
    return {
        "ok": not problems,
        "procedure": proc.name,
        "steps": len(proc.steps),
        "problems": problems,
    }


def _bench(args: argparse.Namespace) -> dict[str, Any]:
    import json

    from ground.bench import run

    if args.n < 10:
        raise ValueError(f"--n={args.n}: expected at least 10 iterations")
    result = run(n=args.n)
    if args.out:
        out = Path(args.out)
        out.mkdir(parents=True, exist_ok=True)
        (out / "ground.json").write_text(json.dumps(result, indent=2))
    return result
