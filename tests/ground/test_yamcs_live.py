"""Yamcs as the operator console, live: one Yamcs 5.12.8 started by this module (loopback
only), a SITL run streamed to it, read back with yamcs-client.

Facts: during the run a parameter subscription sees updates from all three modules;
afterwards every sample the Bolas archive holds, of every channel of every module, is
what Yamcs archived for that parameter (Yamcs also holds the fill values of packets
where the channel had none yet, flagged invalid on the wire, before them); `bolas sitl
--yamcs` pointed at no Yamcs exits 2 before the SITL starts.
"""

from __future__ import annotations

import json
import os
import socket
import threading
import time
from pathlib import Path
from typing import Any

import pytest

from bolas.cli import main
from ground.dictionary import Dictionary
from ground.xtce import xtce_name
from ground.yamcs.instance import Ports, start_yamcs, write_instance
from ground.yamcs.link import YamcsEndpoint, YamcsTcBridge, YamcsTmForwarder, check_reachable
from sim.sitl.config import SitlConfig
from sim.sitl.runner import SitlRun

pytestmark = pytest.mark.timeout(900)


def _free_port(kind: int = socket.SOCK_STREAM) -> int:
    with socket.socket(socket.AF_INET, kind) as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


@pytest.fixture(scope="module")
def flight() -> Dictionary:
    from fsw.core.dictionary import Dictionary as FlightDictionary
    from fsw.flight.module import components

    return Dictionary.from_data(FlightDictionary(components()).export(), "flight export")


@pytest.fixture(scope="module")
def yamcs(flight: Dictionary, tmp_path_factory: pytest.TempPathFactory) -> Any:
    ports = Ports(_free_port(), _free_port(), _free_port(socket.SOCK_DGRAM))
    root = write_instance(tmp_path_factory.mktemp("yamcs"), flight, ports=ports)
    proc = start_yamcs(root)
    endpoint = YamcsEndpoint(f"http://127.0.0.1:{ports.http}", ports.tm_tcp)
    deadline = time.monotonic() + 600
    while True:  # wait for the server's answer (not for a fixed time)
        try:
            check_reachable(endpoint, timeout_s=2.0)
            break
        except ValueError:
            log = (root / "yamcs.log").read_text(errors="replace")
            assert proc.poll() is None, log[-3000:]
            assert time.monotonic() < deadline, log[-3000:]
            time.sleep(0.5)
    yield endpoint, ports
    proc.terminate()
    proc.wait(timeout=120)


def test_sitl_streamed_live_and_archived_values_equal_the_bolas_archive(
    yamcs: tuple[YamcsEndpoint, Ports], flight: Dictionary
) -> None:
    from yamcs.client import YamcsClient

    yamcs = yamcs[0]
    client = YamcsClient(yamcs.url.removeprefix("http://"))
    processor = client.get_processor(yamcs.instance, "realtime")
    watched = [f"/Bolas/m{k}/scheduler/FRAME_COUNT" for k in (1, 2, 3)]
    seen: dict[str, int] = {}
    running = threading.Event()

    def on_data(data: Any) -> None:
        if running.is_set():
            for pv in data.parameters:
                seen[pv.name] = seen.get(pv.name, 0) + 1

    sub = processor.create_parameter_subscription(watched, on_data=on_data, send_from_cache=False)
    forwarder = YamcsTmForwarder(yamcs)
    assert forwarder.wait_connected(120)  # Yamcs's TCP TM link connects to the station
    cfg = SitlConfig(scene="capture-still", start="latched", max_s=12.0, plots=False)
    run = SitlRun(cfg, None, progress=False)
    run.ground.station.forwarders.append(forwarder)
    running.set()
    run.run()
    running.clear()
    assert forwarder.flush(120)  # every packet handed to Yamcs
    forwarder.close()
    during = dict(seen)
    sub.cancel()
    assert set(during) == set(watched) and min(during.values()) >= 5, during
    assert forwarder.sent > 300

    archive = run.ground.archive
    yarch = client.get_archive(yamcs.instance)
    names = {
        f"/Bolas/m{k}/{xtce_name(c.split('.')[0])}/{xtce_name(c.split('.', 1)[1])}": (k, c)
        for k in (1, 2, 3)
        for c in flight.telemetry
    }
    # every HK packet of a structure gives each of its parameters one value in Yamcs: the
    # fill where the validity bit was clear, the sample (what Bolas archived) where set
    packets: dict[tuple[int, int], int] = {}
    for module, decoded in archive.db.execute("SELECT module, decoded FROM packets"):
        d = json.loads(decoded)
        if d.get("kind") == "housekeeping":
            key = (module, d["structure_id"])
            packets[key] = packets.get(key, 0) + 1
    sid_of = {p: s.sid for s in flight.structures.values() for p in s.parameters}
    expected = {n: packets.get((m, sid_of[c]), 0) for n, (m, c) in names.items()}
    deadline = time.monotonic() + 300
    while True:  # until Yamcs has archived every packet (or the deadline)
        got: dict[str, list[Any]] = {n: [] for n in names}
        for data in yarch.stream_parameter_values(list(names)):
            for pv in data.parameters:
                got[pv.name].append(pv.eng_value)
        if all(len(got[n]) >= expected[n] for n in names) or time.monotonic() > deadline:
            break
        time.sleep(1.0)
    compared = 0
    for name, (module, channel) in names.items():
        bolas = [s["value"] for s in archive.samples(channel, module=module)]
        values = got[name]
        assert len(values) == expected[name], (name, len(values), expected[name])
        if flight.telemetry[channel].type == "record":
            values = [json.loads(v) if v else None for v in values]
        tail = values[len(values) - len(bolas) :]
        assert _same(tail, bolas), (name, tail[:3], bolas[:3])
        fill = values[: len(values) - len(bolas)]
        assert all(v in (0, False, "", None) or v != v for v in fill), (name, fill[:3])
        compared += len(bolas)
    assert compared > 1000


def _same(a: list[Any], b: list[Any]) -> bool:
    if len(a) != len(b):
        return False
    for x, y in zip(a, b, strict=True):
        if isinstance(x, float) and isinstance(y, float) and x != x and y != y:
            continue
        if x != y:
            return False
    return True


def test_sitl_with_yamcs_unreachable_exits_2_before_the_run(tmp_path: Path, capsys) -> None:
    port = _free_port()
    out = tmp_path / "run"
    code = main(["sitl", "--out", str(out), "--max-s", "1", "--yamcs", f"http://127.0.0.1:{port}"])
    err = capsys.readouterr().err
    assert code == 2 and "Yamcs not reachable" in err and str(port) in err
    assert not out.exists()  # nothing started, nothing written


def test_commands_from_yamcs_execute_and_complete_critical_fails_forged_executes_nothing(
    yamcs: tuple[YamcsEndpoint, Ports], flight: Dictionary
) -> None:
    """During a SITL run: comms.SEND_HOUSEKEEPING issued with yamcs-client reaches the
    module through the Bolas ground station (signed there) and ends Completed in Yamcs's
    command history; disposal.INFLATE without its arm is refused on board and ends Failed
    with the reason; a forged frame put on the uplink executes nothing."""
    from yamcs.client import YamcsClient

    from drivers.ccsds.framing import encode_frame
    from drivers.ccsds.packets import build_tc
    from drivers.ccsds.pus import encode_function

    endpoint, ports = yamcs
    client = YamcsClient(endpoint.url.removeprefix("http://"))
    processor = client.get_processor(endpoint.instance, "realtime")
    cfg = SitlConfig(scene="capture-still", start="latched", max_s=90.0, plots=False)
    run = SitlRun(cfg, None, progress=False)
    forwarder = YamcsTmForwarder(endpoint)
    assert forwarder.wait_connected(120)
    run.ground.station.forwarders.append(forwarder)
    bridge = YamcsTcBridge(ports.tc_udp, run.ground.station.dictionary)
    send = run.ground.station_link.send_command
    run.ground.consoles.append(lambda t_s: bridge.pump(t_s, send))
    inject: list[bytes] = []  # frames put on module 3's uplink by the SITL thread itself

    def injector(t_s: float) -> None:
        while inject:
            run.ground.links[3].uplink.send(t_s, inject.pop())

    run.ground.consoles.append(injector)
    stop = threading.Event()
    original_done = run._done

    def finished() -> str:  # the run ends once the operator side has seen what it needs
        return original_done() or ("operator done" if stop.is_set() else "")

    run._done = finished  # type: ignore[method-assign]
    seen: dict[str, Any] = {}

    def operator() -> None:  # what an operator does in Yamcs while the SITL flies
        try:
            conn = processor.create_command_connection()
            ok = conn.issue("/Bolas/m1/comms/SEND_HOUSEKEEPING")
            ok.await_complete(timeout=300)
            seen["ok"] = (ok.is_success(), ok.error)
            bad = conn.issue("/Bolas/m2/disposal/INFLATE", args=_inflate_args(flight))
            bad.await_complete(timeout=300)
            seen["bad"] = (bad.is_success(), bad.error, str(bad.attributes))
            channel = run.modules[2].core.telemetry.channel
            seen["executed_before"] = channel("comms.TC_EXECUTED").value or 0
            rejected_before = channel("comms.TC_REJECTED_COUNT").value or 0
            inject.append(encode_frame(forged))
            deadline = time.monotonic() + 120
            while (channel("comms.TC_REJECTED_COUNT").value or 0) <= rejected_before:
                assert time.monotonic() < deadline, "forged frame never arrived"
                time.sleep(0.05)
            seen["rejected"] = (channel("comms.TC_REJECTED_COUNT").value or 0) - rejected_before
            seen["executed_after"] = channel("comms.TC_EXECUTED").value or 0
        except BaseException as error:
            seen["error"] = repr(error)
        finally:
            stop.set()

    opcode = flight.commands["comms.SEND_HOUSEKEEPING"].opcode
    forged = build_tc(3, 5, 8, 1, encode_function(opcode), key=bytes(32 * [7]),
                      spi=3, sequence_number=10**9)  # fmt: skip
    thread = threading.Thread(target=operator, daemon=True)
    thread.start()
    try:
        run.run()
    finally:
        stop.set()
        thread.join(timeout=60)
        bridge.close()
        forwarder.close()
    assert "error" not in seen, seen
    assert seen["ok"] == (True, None), (seen, bridge.rejected)
    is_success, error, attributes = seen["bad"]
    assert not is_success and "not_armed" in f"{error} {attributes}", seen["bad"]
    assert seen["rejected"] == 1 and seen["executed_after"] == seen["executed_before"]


def _inflate_args(flight: Dictionary) -> dict[str, Any]:
    cmd = flight.commands["disposal.INFLATE"]
    return {a.name: (a.min if a.min is not None else 0) for a in cmd.args}


def test_the_yamcs_web_ui_shows_a_module_2_parameter_change(
    yamcs: tuple[YamcsEndpoint, Ports], tmp_path: Path
) -> None:
    """Headless Chromium (selenium, Debian chromium + chromium-driver) on Yamcs's own
    parameter page for /Bolas/m2/scheduler/FRAME_COUNT: during a SITL run the value shown
    changes (two different frame counts of module 2 seen); a screenshot is kept."""
    from selenium import webdriver
    from selenium.webdriver.chrome.options import Options
    from selenium.webdriver.chrome.service import Service

    endpoint, _ = yamcs
    options = Options()
    for flag in ("--headless=new", "--no-sandbox", "--disable-gpu", "--disable-dev-shm-usage"):
        options.add_argument(flag)
    options.binary_location = "/usr/bin/chromium"
    browser = webdriver.Chrome(service=Service("/usr/bin/chromedriver"), options=options)
    page = f"{endpoint.url}/telemetry/parameters/Bolas/m2/scheduler/FRAME_COUNT/-/summary"
    browser.get(f"{page}?c={endpoint.instance}__realtime")
    forwarder = YamcsTmForwarder(endpoint)
    assert forwarder.wait_connected(120)
    cfg = SitlConfig(scene="capture-still", start="latched", max_s=60.0, plots=False)
    run = SitlRun(cfg, None, progress=False)
    run.ground.station.forwarders.append(forwarder)
    shown: list[int] = []
    stop = threading.Event()
    original_done = run._done
    run._done = lambda: original_done() or ("seen" if stop.is_set() else "")  # type: ignore[method-assign]

    def watch() -> None:  # the browser, polled while the SITL flies
        deadline = time.monotonic() + 300
        while time.monotonic() < deadline and len(set(shown)) < 2:
            text = browser.find_element("tag name", "body").text
            _, found, after = text.partition("Current value")
            values = _numbers(after)[:1] if found else []
            frames = run.modules[1].core.telemetry.channel("scheduler.FRAME_COUNT").value or 0
            shown.extend(v for v in values if 0 < v <= frames and v not in shown)
            time.sleep(0.2)
        stop.set()

    thread = threading.Thread(target=watch, daemon=True)
    thread.start()
    try:
        run.run()
    finally:
        stop.set()
        thread.join(timeout=60)
        out = Path(os.environ.get("BOLAS_TEST_OUTPUT", tmp_path))
        out.mkdir(parents=True, exist_ok=True)
        browser.save_screenshot(str(out / "yamcs_m2_frame_count.png"))
        browser.quit()
        forwarder.close()
    assert len(set(shown)) >= 2, shown
    assert (out / "yamcs_m2_frame_count.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def _numbers(text: str) -> list[int]:
    import re

    return [int(m.replace(",", "")) for m in re.findall(r"\b\d[\d,]*\b", text)]


def test_yamcs_encodes_a_command_byte_for_byte_as_bolas_does(
    yamcs: tuple[YamcsEndpoint, Ports], flight: Dictionary
) -> None:
    """power.SET_SWITCH(index=3, on=true) issued in Yamcs: after the CCSDS header, the
    bytes Yamcs sends (PUS-C TC header, opcode, typed arguments) are the ones the Bolas
    ground station encodes for the same command (the issue: they differed)."""
    from yamcs.client import YamcsClient

    from drivers.ccsds.pus import encode_function

    endpoint, ports = yamcs
    bridge = YamcsTcBridge(ports.tc_udp, flight)
    try:
        processor = YamcsClient(endpoint.url.removeprefix("http://")).get_processor(
            endpoint.instance, "realtime"
        )
        processor.issue_command("/Bolas/m1/power/SET_SWITCH", args={"index": 3, "on": True})
        deadline = time.monotonic() + 60
        while not bridge.poll() and time.monotonic() < deadline:
            time.sleep(0.05)
        (cmd,) = bridge.received
        raw = bridge.raw[-1]
    finally:
        bridge.close()
    assert (cmd.module, cmd.command, cmd.args) == (1, "power.SET_SWITCH", {"index": 3, "on": True})
    spec, wire = flight.encode_args("power.SET_SWITCH", {"index": 3, "on": True})
    assert raw[6:11] == bytes((0x2F, 8, 1, 0, 0))  # PUS-C v2, acks, TC[8,1], source 0
    assert raw[11:] == encode_function(spec.opcode, wire)
    assert ((raw[0] << 8) | raw[1]) & 0x7FF == 1
