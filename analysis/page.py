"""Self-contained HTML pages: a replay with a slider, and the live dashboard's page.

Both draw with the same script (analysis/swarm.js), inlined, so a page needs no server, no
network and nothing installed: the replay page carries its scene as JSON; the dashboard's
page asks its server for the swarm's state (tartarus_py/cli/watch.py, docs/traces.md).
"""

from __future__ import annotations

import html
import json
from importlib import resources
from typing import Any

__all__ = ["dashboard_page", "replay_page", "scene_json", "script"]

_CSS = """
body { font: 14px system-ui, sans-serif; margin: 16px; color: #222; }
h1 { font-size: 17px; margin: 0 0 8px; }
#panes { display: flex; gap: 16px; align-items: flex-start; flex-wrap: wrap; }
#view { width: 520px; height: 520px; border: 1px solid #ddd; background: #fff; }
#curve { width: 420px; height: 270px; }
#controls { margin: 8px 0; display: flex; gap: 8px; align-items: center; }
#slider { width: 420px; }
#status { font-variant-numeric: tabular-nums; }
table { border-collapse: collapse; } td { padding: 1px 8px 1px 0; }
#legend { margin: 8px 0; max-width: 520px; display: flex; flex-wrap: wrap; gap: 4px 16px;
          font-size: 13px; }
.key { display: inline-flex; align-items: center; gap: 5px; }
.key svg { width: 14px; height: 14px; }
"""


def script() -> str:
    """The drawing script shared by both pages."""
    return resources.files("tartarus_py.analysis").joinpath("swarm.js").read_text()


def replay_page(scene: dict[str, Any]) -> str:
    """A replay scene (analysis/scenes.py) as one HTML file: slider, play and pause."""
    title = html.escape(scene["title"])
    return f"""<!doctype html>
<html lang="en"><head><meta charset="utf-8"><title>tartarus replay · {title}</title>
<style>{_CSS}</style></head><body>
<h1>{title}</h1>
<div id="controls"><button id="play">play</button>
<input id="slider" type="range" min="0" max="{len(scene["frames"]) - 1}" value="0">
<span id="status"></span></div>
<div id="panes"><div><svg id="view"></svg><div id="legend"></div></div><svg id="curve"></svg></div>
<script id="scene" type="application/json">{scene_json(scene)}</script>
<script>{script()}</script>
<script>
"use strict";
const sc = JSON.parse(document.getElementById("scene").textContent);
const slider = document.getElementById("slider"), status = document.getElementById("status");
const view = document.getElementById("view"), curve = document.getElementById("curve");
const F = sc.frames, tmax = F[F.length - 1].t;
function show(k) {{
  const f = F[k];
  if (sc.kind === "swarm") {{
    drawSwarm(view, sc, f);
    const pts = F.slice(0, k + 1).map((q) => [q.t, q.solved.split("1").length - 1]);
    drawCurve(curve, pts.map(([t, s]) => [t, s / sc.nodes]), tmax, 1, "iterations",
              "fraction solved");
    const s = f.solved.split("1").length - 1;
    status.textContent = `t = ${{f.t.toFixed(1)}} · epoch ${{f.e}} · ${{s}}/${{sc.nodes}} solved`;
  }} else {{
    drawArena(view, sc, F, k);
    const ids = F.map((q) => q.ab), top = Math.max(1, ...ids);
    drawCurve(curve, F.slice(0, k + 1).map((q) => [q.step, q.ab]), F[F.length - 1].step, top,
              "control step", "antibody in control");
    status.textContent = `iteration ${{f.t.toFixed(0)}} · step ${{f.step}} · antibody ${{f.ab}}` +
      ` · light ${{f.light ? "on" : "off"}}`;
  }}
  status.dataset.frame = k;
}}
let timer = null;
document.getElementById("play").onclick = (ev) => {{
  if (timer) {{ clearInterval(timer); timer = null; ev.target.textContent = "play"; return; }}
  ev.target.textContent = "pause";
  timer = setInterval(() => {{
    const k = (+slider.value + 1) % F.length; slider.value = k; show(k);
  }}, 80);
}};
slider.oninput = () => show(+slider.value);
drawLegend(document.getElementById("legend"), sc);
show(0);
</script></body></html>
"""


def dashboard_page(poll_ms: int = 250) -> str:
    """The live dashboard's page: it asks /state every `poll_ms` and draws what it gets."""
    return f"""<!doctype html>
<html lang="en"><head><meta charset="utf-8"><title>tartarus watch</title>
<style>{_CSS}</style></head><body>
<h1 id="title">tartarus watch · waiting for a run</h1>
<div id="status">connecting…</div>
<div id="panes"><div><svg id="view"></svg><div id="legend"></div></div>
<div><svg id="curve"></svg><svg id="rate"></svg><table id="facts"></table></div></div>
<script>{script()}</script>
<script>
"use strict";
const view = document.getElementById("view"), curve = document.getElementById("curve");
const rate = document.getElementById("rate"), facts = document.getElementById("facts");
const status = document.getElementById("status"), title = document.getElementById("title");
async function tick() {{
  let st;
  try {{
    const r = await fetch("/state", {{cache: "no-store"}});
    st = await r.json();
  }} catch (e) {{ status.textContent = "the dashboard's server is gone"; return; }}
  status.dataset.updates = (+(status.dataset.updates || 0) + 1);
  if (!st.run) {{ status.textContent = st.note || "waiting for a run"; return; }}
  title.textContent = `tartarus watch · run ${{st.run}} · ${{st.title}}`;
  const f = st.frame;
  f.dead = st.dead;
  drawSwarm(view, st.scene, f);
  drawLegend(document.getElementById("legend"), {{...st.scene, kind: "swarm"}});
  drawCurve(curve, st.curve, Math.max(st.cap, 1), 1, "iterations", "fraction solved");
  const top = Math.max(1, ...st.rates.map(([t, r]) => r));
  drawCurve(rate, st.rates, Math.max(st.cap, 1), top, "iterations", "messages per second");
  const rows = [["iteration", `${{f.t.toFixed(1)}} of ${{st.cap}}`],
    ["solved", `${{st.solved}} / ${{st.scene.nodes}}`], ["epoch", f.epoch],
    ["messages / s", st.rate.toFixed(0)], ["iPkts", st.scene.ipkts.length],
    ["alive", st.alive], ["dead", st.dead.join(", ") || "none"],
    ["hung", st.hung.join(", ") || "none"],
    ["state", st.phase]];
  facts.innerHTML = rows.map(([k, v]) => `<tr><td>${{k}}</td><td>${{v}}</td></tr>`).join("");
  status.textContent = `run ${{st.run}}: ${{(100 * st.progress).toFixed(0)}} % · ${{st.phase}}`;
  status.dataset.t = f.t;
}}
setInterval(tick, {poll_ms});
tick();
</script></body></html>
"""


def scene_json(sc: dict[str, Any]) -> str:
    """A scene as compact JSON, safe inside an HTML <script> element: no `<` at all (`</script>`
    ends the element, `<!--<script>` makes the parser swallow the rest of the page); in JSON a
    `<` occurs only inside strings, where \\u003c means the same."""
    return json.dumps(sc, separators=(",", ":")).replace("<", "\\u003c")
