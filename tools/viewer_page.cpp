// tools/viewer_page.cpp -- the page of `somato view` (plain HTML, CSS and JavaScript, no
// library, no network): viewerPage() returns it with the marker DATA_JSON where the results
// go (cmd_view.cpp; docs/pictures.md describes the controls and the URL parameters).
#include <string>

namespace somato::cli {

const std::string& viewerPage() {
  static const std::string page = R"HTML(<!DOCTYPE html>
<html lang="en"><head><meta charset="utf-8"><title>somato view</title>
<style>
body{font:13px sans-serif;margin:8px;background:#f4f4f4;color:#222}
#main{display:flex;gap:10px}#side{width:330px}
canvas#view{background:#fff;border:1px solid #bbb;cursor:grab}
fieldset{margin:0 0 8px 0;border:1px solid #ccc}label{margin-right:8px}
#info canvas{background:#fff;border:1px solid #ccc;display:block;margin:2px 0 6px 0}
#errors{color:#b00}
</style></head><body>
<div id="title"></div>
<div id="main"><canvas id="view" width="760" height="560"></canvas>
<div id="side">
<fieldset><legend>time</legend><button id="play">play</button>
<input id="frame" type="range" min="0" max="0" value="0" style="width:200px">
<div id="time"></div></fieldset>
<fieldset id="kinds"><legend>kinds</legend></fieldset>
<fieldset><legend>region</legend><select id="region"><option value="">all</option></select></fieldset>
<fieldset><legend>colour scales</legend><div id="scales"></div></fieldset>
<fieldset><legend>selected wire</legend><div id="info">click a wire</div></fieldset>
<div id="errors"></div><div id="stats"></div>
</div></div>
<script>
"use strict";
window.onerror = function (msg) {
  document.getElementById("errors").textContent += "error: " + msg + "\n";
};
const D = DATA_JSON;
const cv = document.getElementById("view"), g = cv.getContext("2d");
const slider = document.getElementById("frame"), info = document.getElementById("info");
const params = new URLSearchParams(location.hash.slice(1));
const KINDS = ["muscle", "tendon", "ligament", "cartilage"];
let frame = 0, playing = false, selected = -1, yaw = 0.6, pitch = 0.25, zoom = 1;
const shown = {muscle: true, tendon: true, ligament: true, cartilage: true};
let region = "";
const NP = D.paths.length, NF = D.time.length;
// Where path i's points start in a frame's flat point array.
const start = [0];
for (const p of D.paths) start.push(start[start.length - 1] + 3 * p.n);
// Colour scales: over all embedded frames, muscles and passive wires apart (N).
let tmaxMuscle = 0, tmaxPassive = 0;
for (let f = 0; f < NF; f++) for (let i = 0; i < NP; i++) {
  const k = D.paths[i].kind, t = D.tension[f][i];
  if (k === "muscle") tmaxMuscle = Math.max(tmaxMuscle, t);
  else if (k !== "cartilage") tmaxPassive = Math.max(tmaxPassive, t);
}
function mix(a, b, s) { return a.map((x, j) => Math.round(x + (b[j] - x) * s)); }
function muscleColour(s) {
  s = Math.min(1, Math.max(0, s));
  return s <= 0.5 ? mix([255, 230, 0], [255, 140, 0], 2 * s) : mix([255, 140, 0], [200, 0, 0], 2 * s - 1);
}
function passiveColour(s) { return mix([198, 219, 239], [8, 48, 107], Math.min(1, Math.max(0, s))); }
// A number to 4 significant digits without trailing zeros (as C's %.4g for 1e-4 <= |v| < 1e4).
function fmt(v) { return String(Number(v.toPrecision(4))); }
function css(c) { return "rgb(" + c[0] + "," + c[1] + "," + c[2] + ")"; }
function wireColour(i, f) {
  const k = D.paths[i].kind, t = D.tension[f][i];
  if (k === "cartilage") return "rgb(30,160,60)";
  if (k === "muscle") return css(muscleColour(tmaxMuscle > 0 ? t / tmaxMuscle : 0));
  return css(passiveColour(tmaxPassive > 0 ? t / tmaxPassive : 0));
}
function visible(i) {
  const p = D.paths[i];
  return shown[p.kind] && (region === "" || p.region === region);
}
// Orthographic camera: turn by yaw about +Y (up), tilt by pitch, centre on the model.
function project(x, y, z) {
  x -= D.centre[0]; y -= D.centre[1]; z -= D.centre[2];
  const cy = Math.cos(yaw), sy = Math.sin(yaw), cp = Math.cos(pitch), sp = Math.sin(pitch);
  const x1 = cy * x + sy * z, z1 = -sy * x + cy * z;
  const y2 = cp * y - sp * z1, z2 = sp * y + cp * z1;
  const s = zoom * 0.9 * cv.height / D.size;
  return [cv.width / 2 + s * x1, cv.height / 2 - s * y2, z2];
}
function hull(p) {
  p.sort((a, b) => a[0] - b[0] || a[1] - b[1]);
  const cross = (o, a, b) => (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0]);
  const lo = [], hi = [];
  for (const q of p) { while (lo.length >= 2 && cross(lo[lo.length - 2], lo[lo.length - 1], q) <= 0) lo.pop(); lo.push(q); }
  for (let i = p.length - 1; i >= 0; i--) { const q = p[i]; while (hi.length >= 2 && cross(hi[hi.length - 2], hi[hi.length - 1], q) <= 0) hi.pop(); hi.push(q); }
  return lo.slice(0, -1).concat(hi.slice(0, -1));
}
// The screen points of path i in frame f.
function pathPoints(i, f) {
  const a = D.points[f], out = [];
  for (let k = start[i]; k < start[i + 1]; k += 3) out.push(project(a[k], a[k + 1], a[k + 2]));
  return out;
}
function draw() {
  const f = frame;
  g.fillStyle = "#fff"; g.fillRect(0, 0, cv.width, cv.height);
  // Bones: each shape's hull, far to near.
  const shapes = [];
  for (const sh of D.shapes) {
    const b = D.bodies[f].slice(12 * sh.body, 12 * sh.body + 12), pts = [];
    let depth = 0;
    for (let k = 0; k < sh.p.length; k += 3) {
      const x = sh.p[k], y = sh.p[k + 1], z = sh.p[k + 2];
      const q = project(b[9] + b[0] * x + b[1] * y + b[2] * z, b[10] + b[3] * x + b[4] * y + b[5] * z,
                        b[11] + b[6] * x + b[7] * y + b[8] * z);
      depth += q[2]; pts.push(q);
    }
    shapes.push({h: hull(pts), d: depth / pts.length});
  }
  shapes.sort((a, b) => a.d - b.d);
  for (const s of shapes) {
    g.beginPath(); s.h.forEach((q, j) => j ? g.lineTo(q[0], q[1]) : g.moveTo(q[0], q[1]));
    g.closePath(); g.fillStyle = "#e8dcbe"; g.fill(); g.strokeStyle = "#786c54"; g.lineWidth = 1; g.stroke();
  }
  // Wires, least loaded first; the selected one last, outlined.
  const order = [];
  for (let i = 0; i < NP; i++) if (visible(i)) order.push(i);
  order.sort((a, b) => D.tension[f][a] - D.tension[f][b]);
  const thin = NP > 100 ? 1.5 : 2.5;
  for (const i of order.concat(selected >= 0 ? [selected] : [])) {
    const pts = pathPoints(i, f);
    g.beginPath(); pts.forEach((q, j) => j ? g.lineTo(q[0], q[1]) : g.moveTo(q[0], q[1]));
    g.lineCap = g.lineJoin = "round";
    if (i === selected) { g.strokeStyle = "#000"; g.lineWidth = thin + 4; g.stroke(); }
    g.strokeStyle = wireColour(i, f);
    g.lineWidth = D.paths[i].kind === "cartilage" ? thin + 1 : thin + (i === selected ? 1 : 0);
    g.stroke();
  }
  document.getElementById("time").textContent =
    "frame " + f + " of " + NF + ", t = " + D.time[f].toFixed(4) + " s";
  slider.value = f;
  showInfo();
  if (params.has("stats")) stats();
}
// Test support (URL parameter "stats"): painted pixels and a hash of the canvas, in #stats.
function stats() {
  const px = g.getImageData(0, 0, cv.width, cv.height).data;
  let painted = 0, h = 2166136261;
  for (let k = 0; k < px.length; k += 4) {
    if (px[k] !== 255 || px[k + 1] !== 255 || px[k + 2] !== 255) painted++;
    h = Math.imul(h ^ (px[k] + 3 * px[k + 1] + 7 * px[k + 2]), 16777619) >>> 0;
  }
  const el = document.getElementById("stats");
  el.setAttribute("data-painted", painted); el.setAttribute("data-hash", h);
  el.setAttribute("data-frame", frame); el.textContent = "painted " + painted + " px";
}
function plot(values, label, unit) {
  const c = document.createElement("canvas"); c.width = 310; c.height = 90;
  const p = c.getContext("2d"), lo = Math.min(...values), hi = Math.max(...values);
  const span = hi > lo ? hi - lo : 1, X = k => 4 + 302 * (NF > 1 ? k / (NF - 1) : 0);
  const Y = v => 80 - 64 * (v - lo) / span;
  p.font = "10px sans-serif"; p.fillStyle = "#222";
  p.fillText(label + " (" + unit + "): " + fmt(lo) + " .. " + fmt(hi), 4, 10);
  p.beginPath(); values.forEach((v, k) => k ? p.lineTo(X(k), Y(v)) : p.moveTo(X(k), Y(v)));
  p.strokeStyle = "#c00"; p.stroke();
  p.beginPath(); p.moveTo(X(frame), 14); p.lineTo(X(frame), 86); p.strokeStyle = "#888"; p.stroke();
  return c;
}
function showInfo() {
  if (selected < 0) { info.textContent = "click a wire"; return; }
  const p = D.paths[selected];
  info.textContent = "";
  const head = document.createElement("div"); head.id = "selected-name";
  head.textContent = p.name; head.style.fontWeight = "bold"; info.appendChild(head);
  const line = document.createElement("div");
  line.textContent = p.kind + ", region " + p.region + ": tension " +
    fmt(D.tension[frame][selected]) + " N, length " + fmt(D.length[frame][selected]) + " m";
  info.appendChild(line);
  info.appendChild(plot(D.tension.map(r => r[selected]), "tension", "N"));
  info.appendChild(plot(D.length.map(r => r[selected]), "length", "m"));
}
// Selecting a wire: by a click (the nearest visible wire within 6 px) or by name.
function select(i) { selected = i; draw(); }
function wireAt(x, y) {
  let best = -1, bd = 36;
  for (let i = 0; i < NP; i++) {
    if (!visible(i)) continue;
    const pts = pathPoints(i, frame);
    for (let k = 1; k < pts.length; k++) {
      const ax = pts[k - 1][0], ay = pts[k - 1][1], dx = pts[k][0] - ax, dy = pts[k][1] - ay;
      const l2 = dx * dx + dy * dy, s = l2 > 0 ? Math.max(0, Math.min(1, ((x - ax) * dx + (y - ay) * dy) / l2)) : 0;
      const ex = ax + s * dx - x, ey = ay + s * dy - y, d2 = ex * ex + ey * ey;
      if (d2 < bd) { bd = d2; best = i; }
    }
  }
  return best;
}
function selectByName(name) {
  const i = D.paths.findIndex(p => p.name === name);
  if (i < 0) throw new Error("no wire named '" + name + "'");
  select(i);
}
// Mouse: drag to orbit, wheel to zoom, click (no drag) to pick.
let drag = null;
cv.addEventListener("mousedown", e => { drag = {x: e.offsetX, y: e.offsetY, moved: false}; });
cv.addEventListener("mousemove", e => {
  if (!drag) return;
  const dx = e.offsetX - drag.x, dy = e.offsetY - drag.y;
  if (Math.abs(dx) + Math.abs(dy) > 2) drag.moved = true;
  if (!drag.moved) return;
  yaw += dx * 0.01; pitch = Math.max(-1.5, Math.min(1.5, pitch + dy * 0.01));
  drag.x = e.offsetX; drag.y = e.offsetY; draw();
});
cv.addEventListener("mouseup", e => {
  if (drag && !drag.moved) select(wireAt(e.offsetX, e.offsetY));
  drag = null;
});
cv.addEventListener("wheel", e => { e.preventDefault(); zoom *= e.deltaY < 0 ? 1.1 : 1 / 1.1; draw(); });
slider.max = NF - 1;
slider.addEventListener("input", () => { frame = +slider.value; draw(); });
let last = 0, timer = null;
function tick(ts) {
  if (!playing) return;
  if (ts - last >= 1000 * (NF > 1 ? (D.time[NF - 1] - D.time[0]) / (NF - 1) : 0.1)) {
    frame = (frame + 1) % NF; last = ts; draw();
  }
  timer = requestAnimationFrame(tick);
}
document.getElementById("play").addEventListener("click", () => {
  playing = !playing; document.getElementById("play").textContent = playing ? "pause" : "play";
  if (playing) timer = requestAnimationFrame(tick);
});
for (const k of KINDS) {
  const n = D.paths.filter(p => p.kind === k).length;
  if (!n) continue;
  const l = document.createElement("label"), c = document.createElement("input");
  c.type = "checkbox"; c.checked = true; c.id = "kind-" + k;
  c.addEventListener("change", () => { shown[k] = c.checked; draw(); });
  l.appendChild(c); l.appendChild(document.createTextNode(k + " (" + n + ")"));
  document.getElementById("kinds").appendChild(l);
}
const rsel = document.getElementById("region");
for (const r of [...new Set(D.paths.map(p => p.region))]) {
  const o = document.createElement("option"); o.value = o.textContent = r; rsel.appendChild(o);
}
rsel.addEventListener("change", () => { region = rsel.value; draw(); });
document.getElementById("scales").textContent =
  "muscles yellow to red: 0 .. " + fmt(tmaxMuscle) + " N; tendons and ligaments light to dark blue: 0 .. " +
  fmt(tmaxPassive) + " N; cartilages green";
document.getElementById("title").textContent = "somato view: " + D.model + " - " + D.source + " (" + NF +
  " frames" + (D.stride > 1 ? ", every " + D.stride + "th of " + D.frames_in_file : "") + ")";
// URL parameters (after #): frame=K, select=WIRE, yaw=RAD, pitch=RAD, kinds=muscle,tendon, region=R.
if (params.has("frame")) frame = Math.max(0, Math.min(NF - 1, parseInt(params.get("frame"), 10) || 0));
if (params.has("yaw")) yaw = parseFloat(params.get("yaw"));
if (params.has("pitch")) pitch = parseFloat(params.get("pitch"));
if (params.has("kinds")) for (const k of KINDS) {
  shown[k] = params.get("kinds").split(",").includes(k);
  const c = document.getElementById("kind-" + k); if (c) c.checked = shown[k];
}
if (params.has("region")) { region = params.get("region"); rsel.value = region; }
if (params.has("select")) selectByName(params.get("select")); else draw();
</script></body></html>
)HTML";
  return page;
}

}  // namespace somato::cli
