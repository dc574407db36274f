"""One self-contained HTML file that plays a trajectory: no CDN, no server, no network.

A ~150-line inline script projects the points :mod:`.view_data` computed onto a 2D canvas
with a perspective orbit camera (drag to orbit, wheel to zoom, auto-rotate toggle) and plays
the rows at their own timestamps (play/pause, a frame slider, speed).
"""

from __future__ import annotations

import html
import json

from .view_data import ViewData

_TEMPLATE = """<!DOCTYPE html>
<html lang="en">
<head>
<meta charset="utf-8">
<title>__TITLE__</title>
<style>
  html, body { height: 100%; }
  body { margin: 0; font: 13px system-ui, sans-serif; background: #f4f5f7; color: #222; display: flex; flex-direction: column; }
  header { padding: 8px 12px; display: flex; gap: 12px; align-items: center; flex-wrap: wrap; }
  header h1 { font-size: 14px; margin: 0 12px 0 0; }
  #slider { flex: 1; min-width: 200px; }
  canvas { display: block; flex: 1; min-height: 0; width: 100%; background: #fff; cursor: grab; }
  .legend span { display: inline-block; width: 14px; height: 3px; margin: 0 4px 2px 8px; vertical-align: middle; }
</style>
</head>
<body>
<header>
  <h1 id="title"></h1>
  <button id="play">Pause</button>
  <input id="slider" type="range" min="0" value="0">
  <span id="clock"></span>
  <label>speed <select id="speed"><option>0.25</option><option>0.5</option><option selected>1</option><option>2</option></select></label>
  <label><input id="rotate" type="checkbox" checked> rotate</label>
  <span class="legend"><span style="background:#1f5fbf"></span>robot<span style="background:#e07b00"></span>tip path<span style="background:#8a8f98"></span>scene<span style="background:#2e9d5b"></span>attached</span>
</header>
<canvas id="view"></canvas>
<script id="view-data" type="application/json">__DATA__</script>
<script>
"use strict";
const D = JSON.parse(document.getElementById("view-data").textContent);
const canvas = document.getElementById("view"), ctx = canvas.getContext("2d");
const slider = document.getElementById("slider"), clock = document.getElementById("clock");
const playButton = document.getElementById("play"), speedSelect = document.getElementById("speed");
const rotateBox = document.getElementById("rotate");
document.getElementById("title").textContent = D.title;
slider.max = Math.max(D.t.length - 1, 0);

// Orbit camera around the centre of everything drawn.
const all = D.points.flat().concat(D.scene.flatMap(s => [s.slice(0, 3), s.slice(3)]));
const lo = [0, 1, 2].map(i => Math.min(...all.map(p => p[i]), 0));
const hi = [0, 1, 2].map(i => Math.max(...all.map(p => p[i]), 0));
const centre = [0, 1, 2].map(i => (lo[i] + hi[i]) / 2);
const radius = Math.max(0.3, Math.hypot(hi[0] - lo[0], hi[1] - lo[1], hi[2] - lo[2]) / 2);
let yaw = 0.8, pitch = 0.45, distance = 3 * radius;

function project(p) {
  const x = p[0] - centre[0], y = p[1] - centre[1], z = p[2] - centre[2];
  const cy = Math.cos(yaw), sy = Math.sin(yaw), cp = Math.cos(pitch), sp = Math.sin(pitch);
  const xr = cy * x + sy * y, yr = -sy * x + cy * y;            // yaw about z (up)
  // The camera looks along +y', tilted down by pitch: depth along its view axis, height on screen.
  const depth = distance + cp * yr - sp * z, up = sp * yr + cp * z;
  const f = Math.min(canvas.width, canvas.height) * 1.5 / Math.max(depth, 1e-3);
  return [canvas.width / 2 + xr * f, canvas.height / 2 - up * f, depth];
}

function line(a, b, colour, width) {
  const p = project(a), q = project(b);
  ctx.strokeStyle = colour; ctx.lineWidth = width;
  ctx.beginPath(); ctx.moveTo(p[0], p[1]); ctx.lineTo(q[0], q[1]); ctx.stroke();
}

function drawGrid() {
  const step = radius > 1.5 ? 0.5 : 0.1, n = Math.ceil(1.5 * radius / step);
  for (let k = -n; k <= n; k++) {
    line([k * step, -n * step, 0], [k * step, n * step, 0], "#eceef1", 1);
    line([-n * step, k * step, 0], [n * step, k * step, 0], "#eceef1", 1);
  }
  const axis = 0.15;
  line([0, 0, 0], [axis, 0, 0], "#d33", 2); line([0, 0, 0], [0, axis, 0], "#3a3", 2); line([0, 0, 0], [0, 0, axis], "#33d", 2);
}

let frame = 0, playing = D.t.length > 1, playTime = 0, last = null;

function draw() {
  const ratio = window.devicePixelRatio || 1;
  const w = canvas.clientWidth * ratio, h = canvas.clientHeight * ratio;
  if (canvas.width !== w || canvas.height !== h) { canvas.width = w; canvas.height = h; }
  ctx.clearRect(0, 0, canvas.width, canvas.height);
  drawGrid();
  for (const s of D.scene) line(s.slice(0, 3), s.slice(3), "#8a8f98", 1.2 * ratio);
  for (let k = 1; k < D.tip.length; k++) line(D.tip[k - 1], D.tip[k], k <= frame ? "#e07b00" : "#f3d2a8", 1.5 * ratio);
  const pts = D.points[frame] || [];
  (D.attachedPoses[frame] || []).forEach((m, k) => {
    const at = (x, y, z) => [m[0] * x + m[1] * y + m[2] * z + m[9], m[3] * x + m[4] * y + m[5] * z + m[10],
                             m[6] * x + m[7] * y + m[8] * z + m[11]];
    for (const s of D.attached[k]) line(at(s[0], s[1], s[2]), at(s[3], s[4], s[5]), "#2e9d5b", 1.5 * ratio);
  });
  for (const [i, j] of D.edges) line(pts[i], pts[j], "#1f5fbf", 4 * ratio);
  ctx.fillStyle = "#0b2f66";
  for (const p of pts) {
    const q = project(p); ctx.beginPath(); ctx.arc(q[0], q[1], 2.5 * ratio, 0, 2 * Math.PI); ctx.fill();
  }
  const total = D.t.length ? D.t[D.t.length - 1] : 0;
  clock.textContent = `t = ${(D.t[frame] || 0).toFixed(2)} / ${total.toFixed(2)} s  (frame ${frame + 1}/${D.t.length})`;
  slider.value = frame;
}

function tick(now) {
  const dt = last === null ? 0 : (now - last) / 1000; last = now;
  if (rotateBox.checked && !dragging) yaw += 0.25 * dt;
  if (playing && D.t.length > 1) {
    playTime += dt * parseFloat(speedSelect.value);
    const total = D.t[D.t.length - 1];
    if (playTime > total + 0.75) playTime = 0;                   // short pause at the end, then loop
    while (frame < D.t.length - 1 && D.t[frame + 1] <= playTime) frame++;
    if (playTime < D.t[frame]) frame = 0;
  }
  draw();
  requestAnimationFrame(tick);
}

playButton.onclick = () => { playing = !playing; playButton.textContent = playing ? "Pause" : "Play"; };
slider.oninput = () => { frame = parseInt(slider.value, 10); playTime = D.t[frame] || 0; playing = false; playButton.textContent = "Play"; };
let dragging = false, dragX = 0, dragY = 0;
canvas.onpointerdown = e => { dragging = true; dragX = e.clientX; dragY = e.clientY; canvas.setPointerCapture(e.pointerId); };
canvas.onpointerup = () => { dragging = false; };
canvas.onpointermove = e => {
  if (!dragging) return;
  yaw -= (e.clientX - dragX) * 0.01; pitch = Math.max(-1.5, Math.min(1.5, pitch + (e.clientY - dragY) * 0.01));
  dragX = e.clientX; dragY = e.clientY;
};
canvas.onwheel = e => { e.preventDefault(); distance *= Math.exp(e.deltaY * 0.001); };
window.onkeydown = e => { if (e.key === " ") { e.preventDefault(); playButton.onclick(); } };
requestAnimationFrame(tick);
</script>
</body>
</html>
"""


def render_html(view: ViewData) -> str:
    """The complete page; the data sits in a JSON script block (``</`` escaped so it cannot close it)."""
    data = json.dumps(view.to_json(), separators=(",", ":")).replace("</", "<\\/")
    return _TEMPLATE.replace("__TITLE__", html.escape(view.title)).replace("__DATA__", data)
