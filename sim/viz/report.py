"""One self-contained HTML report per run: ``report.html`` (plotly.js embedded, no network).

``sitl_report(run, summary, path)`` for a SITL run: the summary (scene, content hash,
seed, version, result, peak tension), a per-module phase timeline, titled plots (tension
with its every-step peak; the zoomed capture window: tension, strain, penetration;
angular rates; wheel momentum; battery; link: packets per 10 s and sequence gaps, with a
table of frames sent, delivered, lost and corrupted, the loss fraction and the mean rate
per module and direction; map coverage), the map in 3D (the live modules' map points in
the target frame, coloured by module, over the true target's edges; the true coverage
``#map-coverage`` and RMS ``#map-rms-m`` of ``summary.json``), the crawl per module
(steps, edges crossed, distance, grip energy), and an interactive 3D replay of the
capture (tether nodes, modules, target box), steppable with the ``◀ step`` /
``step ▶`` buttons (ids ``replay-prev``, ``replay-next``; the frame time shown in
``#replay-time``) or the slider.

Every value drawn is one the run computed (``sim.sitl.outputs.plotted_series``); the
peak tension shown (``#peak-tension-n``, its ``data-value``) is ``summary.json``'s.
"""

from __future__ import annotations

import html
import json
from pathlib import Path
from typing import Any

import numpy as np

STYLES = ("solid", "dash", "dot")
COLORS = ("#1f77b4", "#d62728", "#2ca02c")  # one per module
CSS = """
body{font-family:system-ui,sans-serif;margin:1.5em auto;max-width:1100px;color:#222}
h1{font-size:1.4em} h2{font-size:1.1em;margin-top:1.6em;border-bottom:1px solid #ccc}
table{border-collapse:collapse} td,th{padding:2px 10px;border-bottom:1px solid #eee;
text-align:left;font-size:.9em} .ok{color:#070} .bad{color:#a00}
button{margin:4px} code{font-size:.85em}
"""


def _fig_html(fig: Any, div_id: str) -> str:
    import plotly.io as pio

    return str(
        pio.to_html(
            fig,
            include_plotlyjs=False,
            full_html=False,
            div_id=div_id,
            config={"displaylogo": False},
            # an autoplay would be interrupted by the first step click, and plotly leaves
            # the interrupted animation's promise rejected with no handler
            auto_play=False,
        )
    )


def _page(title: str, body: list[str]) -> str:
    from plotly.offline import get_plotlyjs

    return (
        "<!DOCTYPE html>\n<html lang='en'><head><meta charset='utf-8'>"
        f"<title>{html.escape(title)}</title><style>{CSS}</style>"
        f"<script>{get_plotlyjs()}</script></head><body>\n" + "\n".join(body) + "\n</body></html>\n"
    )


def _table(rows: list[tuple[str, Any]], ids: dict[str, str] | None = None) -> str:
    ids = ids or {}
    out = ["<table>"]
    for key, value in rows:
        attr = ""
        if key in ids:
            attr = f" id='{ids[key]}' data-value='{html.escape(json.dumps(value))}'"
        shown = f"{value:.6g}" if isinstance(value, float) else str(value)
        out.append(f"<tr><th>{html.escape(key)}</th><td{attr}>{html.escape(shown)}</td></tr>")
    out.append("</table>")
    return "".join(out)


def _lines(title: str, t: np.ndarray, ys: dict[str, np.ndarray], y_label: str) -> Any:
    import plotly.graph_objects as go

    fig = go.Figure()
    for i, (name, y) in enumerate(ys.items()):
        fig.add_trace(go.Scatter(x=t, y=y, name=name, mode="lines", line={"dash": STYLES[i % 3]}))
    fig.update_layout(
        title=title, xaxis_title="t [s]", yaxis_title=y_label, height=330, margin={"t": 60, "b": 40}
    )
    return fig


def _timeline(run: Any, subtitle: str) -> Any:
    """Per-module mode intervals as horizontal bars."""
    import plotly.graph_objects as go

    fig = go.Figure()
    seen: set[str] = set()
    for mid in run.ids:
        changes = sorted((p, n) for n, p in run.phases[mid].items())
        for i, (t0, name) in enumerate(changes):
            t1 = changes[i + 1][0] if i + 1 < len(changes) else run.t
            fig.add_trace(
                go.Bar(
                    x=[max(t1 - t0, 1e-3)],
                    y=[f"module {mid}"],
                    base=[t0],
                    orientation="h",
                    name=name,
                    legendgroup=name,
                    showlegend=name not in seen,
                    hovertemplate=f"{name}: %{{base:.2f}} s … {t1:.2f} s<extra></extra>",
                )
            )
            seen.add(name)
    fig.update_layout(
        barmode="stack",
        title=f"phases per module<br><sub>{subtitle}</sub>",
        xaxis_title="t [s] (log scale: the capture is seconds, mapping minutes)",
        xaxis_type="log",
        height=300,
    )
    return fig


def _edges_trace(vertices: np.ndarray, edges: Any, name: str = "target") -> Any:
    """The target's edges as one 3D line trace: ``vertices`` (V, 3) in the frame drawn
    [m], ``edges`` (E, 2) vertex index pairs (each edge a segment, None between them)."""
    import plotly.graph_objects as go

    v = np.asarray(vertices, dtype=float)
    xyz: list[list[float | None]] = [[], [], []]
    for a, b in edges:
        for c in range(3):
            xyz[c] += [float(v[a, c]), float(v[b, c]), None]
    return go.Scatter3d(x=xyz[0], y=xyz[1], z=xyz[2], mode="lines", name=name,
                        line={"color": "#666", "width": 3})  # fmt: skip


def _replay(
    frames: list[tuple[float, np.ndarray, np.ndarray]],
    model: Any,
    subtitle: str,
    what: str = "capture",
    max_frames: int = 90,
) -> tuple[Any, list[float]]:
    """3D replay: ``frames`` of (t_s, point positions (P, 3), target pose [r_I, q_IT] (7,)):
    tether nodes per arm, modules, the target's edges, one plotly frame each."""
    import plotly.graph_objects as go
    from scipy.spatial.transform import Rotation

    pick = np.unique(np.linspace(0, len(frames) - 1, min(max_frames, len(frames))).round())
    m = model

    def traces(i: int) -> list[Any]:
        _, x, pose = frames[i]
        out = [_edges_trace(Rotation.from_quat(pose[3:]).apply(m.vertices) + pose[:3], m.edges)]
        for k in range(m.n_modules):
            idx = m.arm_points(k)
            out.append(go.Scatter3d(x=x[idx, 0].tolist(), y=x[idx, 1].tolist(),
                                    z=x[idx, 2].tolist(), mode="lines+markers",
                                    name=f"arm {k + 1}", marker={"size": 2},
                                    line={"width": 4}))  # fmt: skip
        return out

    times = [float(frames[int(i)][0]) for i in pick]
    c = frames[0][2][:3]
    rng = [[c[j] - 2.5, c[j] + 2.5] for j in range(3)]
    fig = go.Figure(
        data=traces(int(pick[0])),
        frames=[go.Frame(data=traces(int(i)), name=f"{times[j]:.3f}") for j, i in enumerate(pick)],
    )
    steps = [{"args": [[f"{tt:.3f}"], {"mode": "immediate", "frame": {"duration": 0,
              "redraw": True}, "transition": {"duration": 0}}], "label": f"{tt:.2f}",
              "method": "animate"} for tt in times]  # fmt: skip
    fig.update_layout(
        title=f"{what} replay (inertial frame I)<br><sub>{subtitle}</sub>", height=560,
        scene={"xaxis": {"range": rng[0], "title": "x_I [m]"},
               "yaxis": {"range": rng[1], "title": "y_I [m]"},
               "zaxis": {"range": rng[2], "title": "z_I [m]"}, "aspectmode": "cube"},
        sliders=[{"steps": steps, "currentvalue": {"prefix": "t = ", "suffix": " s"}}],
        updatemenus=[{"type": "buttons", "buttons": [{"label": "play", "method": "animate",
                      "args": [None, {"frame": {"duration": 80, "redraw": True}}]}]}],
    )  # fmt: skip
    return fig, times


def _replay_html(fig: Any, times: list[float]) -> list[str]:
    return [
        _fig_html(fig, "replay"),
        REPLAY_JS % {"n": len(times), "t0": f"{times[0]:.3f}", "times": json.dumps(times)},
    ]


REPLAY_JS = """
<div><button id='replay-prev'>◀ step</button><button id='replay-next'>step ▶</button>
frame <span id='replay-index'>0</span> of <span id='replay-count'>%(n)d</span>,
t = <span id='replay-time'>%(t0)s</span> s</div>
<script>
(function(){
  var times = %(times)s, i = 0, busy = false, div = document.getElementById('replay');
  // one animation at a time: a click during one only moves the target index ``i``, and
  // the frame shown catches up when it ends (an interrupted plotly animation rejects
  // promises of its own, which would reach the console as uncaught)
  function run(){
    busy = true;
    var k = i, name = times[k].toFixed(3);
    function done(){
      document.getElementById('replay-index').textContent = String(k);
      document.getElementById('replay-time').textContent = name;
      busy = false;
      if (i !== k) run();
    }
    Plotly.animate(div, [name], {mode:'immediate', frame:{duration:0, redraw:true},
                                 transition:{duration:0}}).then(done, done);
  }
  function show(j){
    i = Math.max(0, Math.min(times.length - 1, j));
    if (!busy) run();
  }
  document.getElementById('replay-next').onclick = function(){ show(i + 1); };
  document.getElementById('replay-prev').onclick = function(){ show(i - 1); };
})();
</script>
"""


def _link(run: Any, subtitle: str) -> Any:
    """Packets received per 10 s per module and the sequence gaps the ground saw."""
    import plotly.graph_objects as go

    fig = go.Figure()
    packets = run.ground.archive.packets()
    edges = np.arange(0.0, run.t + 10.0, 10.0)
    for i, mid in enumerate(run.ids):
        rx = np.array([p["rx_t_s"] for p in packets if p["module"] == mid], dtype=float)
        counts, _ = np.histogram(rx, bins=edges)
        fig.add_trace(
            go.Scatter(
                x=edges[:-1],
                y=counts,
                mode="lines",
                name=f"module {mid}",
                line={"dash": STYLES[i % 3], "shape": "hv"},
            )
        )
    gaps = run.ground.archive.gaps()
    if gaps:
        fig.add_trace(
            go.Scatter(
                x=[g.get("rx_t_s", g.get("t_s", 0.0)) for g in gaps],
                y=[g.get("missing", 1) for g in gaps],
                mode="markers",
                name="gap (missing)",
            )
        )
    fig.update_layout(
        title=f"downlink: packets received per 10 s, gaps<br><sub>{subtitle}</sub>",
        xaxis_title="ground receive time [s]",
        yaxis_title="packets",
        height=330,
    )
    return fig


def _grid(table_id: str, header: list[str], rows: list[tuple[int, list[tuple[str, Any]]]]) -> str:
    """A per-module table: ``rows`` of (module id, [(key, value), ...]) under ``header``
    (the first column the module); each value's cell carries ``data-key``
    ("<table_id>.<key>.<module>") and ``data-value`` (its JSON) for scripts and tests."""
    out = [f"<table id='{table_id}'><tr>", *[f"<th>{html.escape(h)}</th>" for h in header], "</tr>"]
    for mid, cells in rows:
        out.append(f"<tr><td>module {mid}</td>")
        for key, value in cells:
            shown = f"{value:.6g}" if isinstance(value, float) else str(value)
            out.append(
                f"<td data-key='{table_id}.{key}.{mid}' "
                f"data-value='{html.escape(json.dumps(value))}'>{html.escape(shown)}</td>"
            )
        out.append("</tr>")
    out.append("</table>")
    return "".join(out)


def _link_table(summary: dict[str, Any]) -> str:
    """Per module and direction: frames sent, delivered, lost (random, in an outage),
    corrupted (bit errors, dropped by the CRC), the loss fraction and the mean rate sent
    [bit/s over the simulated time]; from ``summary["ground"]["links"]``."""
    sim_s = float(summary.get("sim_s") or 0.0)
    rows = []
    for m, both in sorted(summary["ground"]["links"].items(), key=lambda kv: int(kv[0])):
        cells: list[tuple[str, Any]] = []
        for way in ("downlink", "uplink"):
            st = both[way]
            lost = int(st["lost_random"]) + int(st["lost_outage"])
            sent = int(st["sent"])
            cells += [
                (f"{way}_sent", sent),
                (f"{way}_delivered", int(st["delivered"])),
                (f"{way}_lost", lost),
                (f"{way}_corrupted", int(st["corrupted"])),
                (f"{way}_loss", (lost + int(st["corrupted"])) / sent if sent else 0.0),
            ]
            if way == "downlink":
                rate = 8.0 * int(st["bytes_sent"]) / sim_s if sim_s > 0 else 0.0
                cells.append(("downlink_rate_bps", rate))
        rows.append((int(m), cells))
    header = [
        "module",
        "downlink frames sent",
        "delivered",
        "lost",
        "corrupted",
        "loss",
        "mean rate sent [bit/s]",
        "uplink frames sent",
        "delivered",
        "lost",
        "corrupted",
        "loss",
    ]
    return _grid("link", header, rows)


def map_points(run: Any) -> dict[int, np.ndarray]:
    """The live modules' flight map points, by module id: (K, 3) each, target frame T [m]
    (each module's mapping app's ``map.points()``; a lost module's map is left out, as
    the SITL's map truth leaves it out)."""
    out: dict[int, np.ndarray] = {}
    for k, h in enumerate(run.modules):
        app = getattr(h.obj, "apps", {}).get("mapping")
        if run.alive[k] and app is not None and hasattr(app, "map"):
            out[run.ids[k]] = np.asarray(app.map.points(), dtype=float).reshape(-1, 3)
    return out


def _map_view(run: Any, summary: dict[str, Any], subtitle: str) -> Any:
    """The union of the live modules' map points (T frame), coloured by module, with the
    true target's edges; titled with the true coverage and RMS of ``summary["map"]``."""
    import plotly.graph_objects as go

    model = run.plant.model
    fig = go.Figure([_edges_trace(model.vertices, model.edges, "true target")])
    for mid, pts in map_points(run).items():
        fig.add_trace(
            go.Scatter3d(
                x=pts[:, 0],
                y=pts[:, 1],
                z=pts[:, 2],
                mode="markers",
                name=f"module {mid} map ({len(pts)} points)",
                meta={"module": mid},
                marker={"size": 2, "color": COLORS[(mid - 1) % 3]},
            )
        )
    truth = summary["map"]
    rms = truth.get("rms_m")
    rms_text = "—" if rms is None else f"{1e3 * rms:.1f} mm"
    fig.update_layout(
        title=f"mapped surface (target frame T): true coverage {truth['coverage']:.3f}, "
        f"RMS {rms_text}, {truth['points']} points<br><sub>{subtitle}</sub>",
        height=560,
        scene={
            "xaxis": {"title": "x_T [m]"},
            "yaxis": {"title": "y_T [m]"},
            "zaxis": {"title": "z_T [m]"},
            "aspectmode": "data",
        },
    )
    return fig


def _map_section(run: Any, summary: dict[str, Any], subtitle: str) -> list[str]:
    """The 3D map, its truth figures (``#map-coverage``, ``#map-rms-m``: summary.json's
    values) and the crawl table (steps, edges crossed, distance [m], grip energy [J])."""
    truth = summary["map"]
    rows = [
        ("true coverage", truth["coverage"]),
        ("required coverage", truth["required_coverage"]),
        ("RMS to the true surface [m]", truth.get("rms_m")),
        ("p95 to the true surface [m]", truth.get("p95_m")),
        ("map points", truth["points"]),
    ]
    ids = {"true coverage": "map-coverage", "RMS to the true surface [m]": "map-rms-m"}
    crawl = summary["crawl"]
    keys = (
        ("steps", "steps"),
        ("edges_crossed", "edges crossed"),
        ("distance_m", "distance [m]"),
        ("grip_energy_j", "grip energy [J]"),
    )
    crawl_rows = [(mid, [(key, crawl[key][k]) for key, _ in keys]) for k, mid in enumerate(run.ids)]
    return [
        "<h2>Map</h2>",
        _fig_html(_map_view(run, summary, subtitle), "map3d"),
        _table(rows, ids),
        "<h2>Crawl</h2>",
        _grid("crawl", ["module", *(label for _, label in keys)], crawl_rows),
    ]


def sitl_report(run: Any, summary: dict[str, Any], path: Path) -> Path:
    """Write the SITL run's report (see the module docstring); returns ``path``."""
    from sim.sitl.outputs import plotted_series, title

    sub = title(run)
    drawn = plotted_series(run)
    t = drawn["t"]
    r = run.records
    ok = summary["ok"]
    body = [
        f"<h1>Bolas SITL — {html.escape(str(summary['scene_name']))}</h1>",
        f"<p class='{'ok' if ok else 'bad'}' id='result'>{'ok' if ok else 'FAILED'}: "
        f"{html.escape(summary['end_reason'])}"
        + "".join(f"<br>{html.escape(f)}" for f in summary["failures"])
        + "</p>",
    ]
    rows = [
        ("scene", summary["scene"]),
        ("scene sha256", summary["scene_sha256"]),
        ("description", summary["scene_description"]),
        ("seed", summary["seed"]),
        ("start", summary["start"]),
        ("bolas", sub.rsplit("bolas ", 1)[-1]),
        ("captured", summary["captured"]),
        ("latched modules", summary["latched_modules"]),
        ("peak tension [N]", summary["peak_tension_n"]),
        ("map coverage", summary["map_coverage"]),
        ("inflated modules", summary["inflated_modules"]),
        ("ballistic coefficient after [kg/m²]", summary["ballistic_coefficient_after"]),
        ("predicted lifetime [years]", summary["predicted_lifetime_years"]),
        ("simulated [s]", summary["sim_s"]),
        ("wall [s]", summary["wall_s"]),
        ("telemetry sha256", summary["telemetry_sha256"]),
    ]
    body += ["<h2>Summary</h2>", _table(rows, {"peak tension [N]": "peak-tension-n"})]
    body += ["<h2>Phases</h2>", _fig_html(_timeline(run, sub), "timeline")]
    tension = {f"module {k + 1}": drawn["tension"][:, k] for k in range(3)}
    tension["peak at any step"] = drawn["tension_peak"]
    figs = [
        (
            "tension",
            _lines(
                f"tether tension (peak since previous sample)<br><sub>{sub}</sub>",
                t,
                tension,
                "tension [N]",
            ),
        )
    ]
    cap = drawn["capture"]
    if len(cap):
        import plotly.graph_objects as go
        from plotly.subplots import make_subplots

        fig = make_subplots(
            rows=3,
            cols=1,
            shared_xaxes=True,
            subplot_titles=("tension [N]", "max strain", "max penetration [mm]"),
        )
        for k in range(3):
            fig.add_trace(
                go.Scatter(
                    x=cap[:, 0], y=cap[:, 1 + k], name=f"module {k + 1}", line={"dash": STYLES[k]}
                ),
                row=1,
                col=1,
            )
        fig.add_trace(
            go.Scatter(
                x=cap[:, 0],
                y=cap[:, 4],
                name="peak at any step",
                mode="markers",
                marker={"size": 4},
            ),
            row=1,
            col=1,
        )
        fig.add_trace(go.Scatter(x=cap[:, 0], y=cap[:, 5], name="strain"), row=2, col=1)
        fig.add_trace(go.Scatter(x=cap[:, 0], y=1e3 * cap[:, 6], name="penetration"), row=3, col=1)
        fig.update_layout(
            title=f"capture window (tethered phase, per 20 ms frame)<br><sub>{sub}</sub>",
            height=620,
        )
        fig.update_xaxes(title_text="t [s]", row=3, col=1)
        figs.append(("capture-window", fig))
    rate = np.array(r["rate"], dtype=float)
    figs.append(
        (
            "rates",
            _lines(
                f"body angular rate |ω_B|<br><sub>{sub}</sub>",
                t,
                {f"module {k + 1}": rate[:, k] for k in range(3)},
                "rad/s",
            ),
        )
    )
    wheel = np.linalg.norm(np.array(r["wheel"], dtype=float), axis=2)
    figs.append(
        (
            "wheels",
            _lines(
                f"reaction wheel momentum |h_w|<br><sub>{sub}</sub>",
                t,
                {f"module {k + 1}": wheel[:, k] for k in range(3)},
                "N·m·s",
            ),
        )
    )
    soc = np.array(r["soc"], dtype=float)
    figs.append(
        (
            "power",
            _lines(
                f"battery state of charge<br><sub>{sub}</sub>",
                t,
                {f"module {k + 1}": soc[:, k] for k in range(3)},
                "SoC",
            ),
        )
    )
    figs.append(("link", _link(run, sub)))
    cov = np.array([[np.nan if c is None else c for c in row] for row in r["coverage"]])
    figs.append(
        (
            "map",
            _lines(
                f"map coverage (flight telemetry)<br><sub>{sub}</sub>",
                t,
                {f"module {k + 1}": cov[:, k] for k in range(3)},
                "coverage",
            ),
        )
    )
    body.append("<h2>Plots</h2>")
    for name, f in figs:
        body.append(_fig_html(f, name))
        if name == "link":
            body.append(_link_table(summary))
    body += _map_section(run, summary, sub)
    if run.capture_frames:
        frames = [(t, x, pose) for t, x, pose, _ in run.capture_frames]
        fig, times = _replay(frames, run.plant.model, sub)
        body += ["<h2>Capture replay</h2>", *_replay_html(fig, times)]
    else:
        body.append("<h2>Capture replay</h2><p>No tethered phase in this run (latched start).</p>")
    path.write_text(_page(f"Bolas SITL {summary['scene_name']}", body), encoding="utf-8")
    return path


def physics_report(result: Any, scene: Any, summary: dict[str, Any], path: Path) -> Path:
    """``bolas sim run``'s report: summary, the sampled maximum tension with the run's
    every-step peak, energy, nodes in contact, and the 3D replay of the samples."""
    from sim.physics.run import ENERGY_NAMES
    from sim.scenes.loader import scene_sha256
    from sim.sitl.outputs import version

    sub = f"{scene.name} · seed {scene.seed} · bolas {version()}"
    t = np.asarray(result.t, dtype=float)
    rows = [("scene", scene.name), ("scene sha256", scene_sha256(scene)),
            ("description", scene.description), ("captured", summary.get("captured")),
            ("peak tension [N]", summary["peak_tension_n"]),
            ("simulated [s]", float(t[-1]) if len(t) else 0.0),
            ("steps", result.steps), *_wall_rows(result, summary)]  # fmt: skip
    body = [f"<h1>Bolas plant run — {html.escape(scene.name)}</h1>", "<h2>Summary</h2>",
            _table(rows, {"peak tension [N]": "peak-tension-n"})]  # fmt: skip
    peak = np.full(len(t), summary["peak_tension_n"])
    energy = np.asarray(result.energy)
    figs = [
        _lines(f"largest segment tension at each sample, and the run's every-step peak"
               f"<br><sub>{sub}</sub>", t,
               {"at the sample": np.asarray(result.tension_max), "peak at any step": peak},
               "tension [N]"),
        _lines(f"energy<br><sub>{sub}</sub>", t,
               {name: energy[:, i] for i, name in enumerate(ENERGY_NAMES)},
               "J"),
        _lines(f"tether nodes in contact<br><sub>{sub}</sub>", t,
               {"nodes": np.asarray(result.in_contact, dtype=float)}, "count"),
    ]  # fmt: skip
    body.append("<h2>Plots</h2>")
    body += [_fig_html(f, f"plot-{i}") for i, f in enumerate(figs)]
    frames = [(float(t[i]), result.x[i], np.concatenate([result.tr[i], result.tq[i]]))
              for i in range(len(t))]  # fmt: skip
    fig, times = _replay(frames, result.model, sub, what="plant run")
    body += ["<h2>Replay</h2>", *_replay_html(fig, times)]
    path.write_text(_page(f"Bolas plant run {scene.name}", body), encoding="utf-8")
    return path


def _wall_rows(result: Any, summary: dict[str, Any]) -> list[tuple[str, Any]]:
    """The wall time [s] of a plant run's parts (``bolas sim run``'s ``summary["wall"]``;
    the integration alone without it)."""
    wall = summary.get("wall")
    if not wall:
        return [("integration wall [s]", result.wall_s)]
    return [
        ("compile wall [s]", wall["compile_s"]),
        ("kernel warm-up wall [s]", wall["warm_up_s"]),
        ("run wall [s]", wall["run_s"]),
        ("of it integration [s]", wall["integrate_s"]),
    ]


def campaign_report(
    summary: dict[str, Any], records: list[dict[str, Any]], names: list[str], path: Path
) -> Path:
    """``bolas campaign``'s report: the summary (success rate, outcomes, failure causes),
    each dispersed parameter against each case's outcome, and the case table."""
    import plotly.graph_objects as go

    from sim.sitl.outputs import version

    sub = f"{summary['scene']} · seed {summary['seed']} · bolas {version()}"
    success = summary.get("success") or {}
    rows = [("scene", summary["scene"]), ("runner", summary["runner"]),
            ("cases done", f"{summary['cases_done']} of {summary['runs']}"),
            ("success", json.dumps(success)), ("outcomes", json.dumps(summary["outcomes"])),
            ("failure causes", json.dumps(summary["failure_causes"]))]  # fmt: skip
    body = [f"<h1>Bolas campaign — {html.escape(str(summary['scene']))}</h1>",
            "<h2>Summary</h2>", _table(rows)]  # fmt: skip
    outcomes = sorted({r["outcome"] for r in records})
    for name in names:
        fig = go.Figure()
        for o in outcomes:
            mine = [r for r in records if r["outcome"] == o]
            x = [r["params"].get(name) for r in mine]
            y = [r["index"] for r in mine]
            fig.add_trace(go.Scatter(x=x, y=y, mode="markers", name=o))
        fig.update_layout(title=f"{name} per case, by outcome<br><sub>{sub}</sub>",
                          xaxis_title=name, yaxis_title="case", height=330)  # fmt: skip
        body.append(_fig_html(fig, f"param-{name}"))
    table = ["<h2>Cases</h2><table><tr><th>case</th><th>outcome</th><th>cause</th>",
             *[f"<th>{html.escape(n)}</th>" for n in names], "</tr>"]  # fmt: skip
    for r in sorted(records, key=lambda r: r["index"]):
        cells = [
            r["index"],
            r["outcome"],
            r.get("cause") or "",
            *(r["params"].get(n) for n in names),
        ]
        table.append("<tr>" + "".join(f"<td>{html.escape(str(c))}</td>" for c in cells) + "</tr>")
    table.append("</table>")
    body += table
    path.write_text(_page(f"Bolas campaign {summary['scene']}", body), encoding="utf-8")
    return path
