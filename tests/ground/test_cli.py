"""`bolas ground …` end to end through the front door (bolas.cli.main).

Facts: keygen writes owner-only (0600) keys; a frame written by `send` is accepted by
the flight-side acceptor with the same key (and refused on replay); the archive commands
return what was ingested; bad input exits 2 with a message naming the field.
"""

import json
import stat

from bolas.cli import main
from drivers.ccsds.auth import Accepted, RejectReason, TelecommandAcceptor
from drivers.ccsds.framing import KissDeframer, encode_frame
from drivers.ccsds.keys import load_key
from drivers.ccsds.source import TelemetrySource
from tests.ground.conftest import DICTIONARY, hk


def _run(capsys, *argv):
    code = main([*argv, "--json"])
    out = capsys.readouterr()
    return code, (json.loads(out.out) if out.out.strip() else None), out.err


def test_keygen_send_and_the_module_accepts_it(tmp_path, capsys, monkeypatch):
    keys = tmp_path / "keys"
    code, res, _ = _run(capsys, "ground", "keygen", "--out", str(keys), "--modules", "1", "2")
    assert code == 0 and len(res["written"]) == 2
    for path in res["written"]:
        assert stat.S_IMODE((tmp_path / path).stat().st_mode) == 0o600
    dict_path = tmp_path / "dictionary.json"
    dict_path.write_text(json.dumps(DICTIONARY))
    monkeypatch.setenv("BOLAS_KEY_DIR", str(keys))
    monkeypatch.setenv("BOLAS_DICTIONARY", str(dict_path))
    monkeypatch.setenv("BOLAS_GROUND_STATE", str(tmp_path / "seq.json"))
    out = tmp_path / "uplink.bin"
    code, res, _ = _run(
        capsys, "ground", "send", "1", "adcs.SET_GAIN", "kp=0.5", "axis=2", "--link", f"file:{out}"
    )
    assert code == 0 and res["sequence_number"] == 1 and res["args"] == [0.5, 2]
    state = (tmp_path / "seq.json").read_bytes()
    code, res2, _ = _run(capsys, "ground", "send", "1", "ping", "--dry-run")
    assert code == 0 and res2["sequence_number"] == 2  # the number the next send will use
    assert (tmp_path / "seq.json").read_bytes() == state  # … but a dry run used none
    code, res3, _ = _run(capsys, "ground", "send", "1", "ping", "--link", f"file:{tmp_path / 'p'}")
    assert code == 0 and res3["sequence_number"] == 2
    acceptor = TelecommandAcceptor(1, load_key(1, env={"BOLAS_KEY_DIR": str(keys)}))
    (packet,) = list(KissDeframer().feed(out.read_bytes()))
    result = acceptor.accept(packet, 0.0)
    assert isinstance(result, Accepted) and result.command.opcode == 513
    assert acceptor.accept(packet, 1.0).reason == RejectReason.REPLAYED
    # module 2's key does not open module 1's command
    other = TelecommandAcceptor(2, load_key(2, env={"BOLAS_KEY_DIR": str(keys)}))
    assert other.accept(packet, 0.0).reason == RejectReason.WRONG_DESTINATION


def test_send_refuses_bad_input_with_exit_2(tmp_path, capsys, monkeypatch):
    dict_path = tmp_path / "d.json"
    dict_path.write_text(json.dumps(DICTIONARY))
    monkeypatch.setenv("BOLAS_KEY_1", bytes(range(17, 49)).hex())
    monkeypatch.setenv("BOLAS_GROUND_STATE", str(tmp_path / "seq.json"))
    base = ["ground", "send", "1", "--dictionary", str(dict_path), "--dry-run"]
    code, _, err = _run(capsys, *base[:3], "adcs.SET_GAIN", "kp=99", "axis=0", *base[3:])
    assert code == 2 and "'kp' = '99': out of range" in err
    code, _, err = _run(capsys, *base[:3], "comms.NOOP", "--dictionary", str(dict_path))
    assert code == 2 and "--link" in err
    code, _, err = _run(capsys, *base[:3], "comms.NOOP", "--arm", *base[3:])
    assert code == 2 and "not a critical command" in err
    assert not (tmp_path / "seq.json").exists()  # nothing was built, no number used


def test_ingest_then_query_plot_export(tmp_path, capsys):
    dict_path = tmp_path / "d.json"
    dict_path.write_text(json.dumps(DICTIONARY))
    src = TelemetrySource(1)
    stream = b"".join(
        encode_frame(hk(src, float(t), {769: 7.0 + 0.01 * t, 770: -t})) for t in range(10)
    )
    src.ping_reply(10.0)  # never sent: a gap
    stream += encode_frame(src.event(11.0, 4, [("str", "bad_tag")]))
    (tmp_path / "down.bin").write_bytes(stream + b"\xc0\x00junk\xc0")
    archive = str(tmp_path / "a.sqlite")
    code, res, _ = _run(
        capsys,
        "ground",
        "ingest",
        str(tmp_path / "down.bin"),
        "--module",
        "1",
        "--archive",
        archive,
        "--dictionary",
        str(dict_path),
    )
    assert code == 0 and res["packets_in_archive"] == 11 and res["gaps_in_archive"] == 1
    code, res, _ = _run(
        capsys, "ground", "tlm", "power.battery_v", "--archive", archive, "--since", "5"
    )
    assert res["count"] == 5 and res["samples"][0]["t_s"] == 5.0
    assert res["samples"][0]["units"] == "V"
    code, res, _ = _run(capsys, "ground", "events", "--archive", archive)
    assert res["events"][0]["text"] == "telecommand rejected: bad_tag"
    code, res, _ = _run(capsys, "ground", "gaps", "--archive", archive)
    assert res["missing"] == 1
    png = tmp_path / "p.png"
    code, res, _ = _run(
        capsys,
        "ground",
        "plot",
        "power.battery_v",
        "power.soc",
        "--archive",
        archive,
        "--out",
        str(png),
    )
    assert code == 0 and png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    code, res, _ = _run(
        capsys, "ground", "export", "--csv", str(tmp_path / "x.csv"), "--archive", archive
    )
    assert res["rows"] == 20
    code, _, err = _run(capsys, "ground", "tlm", "power.nope", "--archive", archive)
    assert code == 2 and "power.nope" in err
    code, _, err = _run(capsys, "ground", "tlm", "x", "--archive", str(tmp_path / "none.db"))
    assert code == 2 and "does not exist" in err


def test_xtce_and_procedure_commands(tmp_path, capsys):
    dict_path = tmp_path / "d.json"
    dict_path.write_text(json.dumps(DICTIONARY))
    code, res, _ = _run(
        capsys, "ground", "xtce", "--dictionary", str(dict_path), "--out", str(tmp_path / "b.xml")
    )
    assert code == 0 and res["commands"] == 4 and res["telemetry"] == 5
    proc = tmp_path / "p.toml"
    proc.write_text('name = "p"\n[[steps]]\naction = "delay"\nduration_s = 1\n')
    code, res, _ = _run(capsys, "ground", "procedure", str(proc), "--dictionary", str(dict_path))
    assert code == 0 and res["ok"] is True
    proc.write_text('name = "p"\n[[steps]]\naction = "delay"\nduration_s = -1\n')
    code, _, err = _run(capsys, "ground", "procedure", str(proc))
    assert code == 2 and "step 1 (delay) duration_s = -1" in err


def test_bench_ground_runs_and_is_consistent(capsys):
    """Link capacity is closed form: a frame of b bytes takes 8 b / 9600 s at 9600 bit/s."""
    code, res, _ = _run(capsys, "bench", "ground", "--n", "20")
    assert code == 0 and res["archive_ingest_packets_per_s"] > 0
    assert res["hk_airtime_s_at_9600"] == res["hk_frame_bytes"] * 8 / 9600
