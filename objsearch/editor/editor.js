// objsearch world edit: the world drawn over its map; edits stay in the page until Save, which
// sends the whole document to the server (it validates as `world check` does, then writes).
"use strict";
let state = null;          // {world, map, vocabulary, room_types, version: the digest of the file loaded}
let dirty = false;         // edits not saved yet: leaving the page asks first
let scale = 1;             // screen pixels per map cell
let selected = -1;         // index of the selected room
let picked = -1;           // index of the selected object
let mode = null;           // what the next click does: "object", "entrance", "home", "merge" or null
let drag = null;           // an object being dragged: {el, from: [x, y], orig, moved}
let checks = 0;            // number of the latest check request: an older answer is not shown

const $ = (id) => document.getElementById(id);
const SVG = "http://www.w3.org/2000/svg";
const say = (text) => { $("status").textContent = text; };
const round = (v, d = 3) => +v.toFixed(d);
const DEG = Math.PI / 180;

function toScreen(x, y) {  // map-frame metres -> screen pixels (origin yaw 0, as map_server maps are)
  const m = state.map;
  return [(x - m.origin[0]) / m.resolution * scale, (m.height - (y - m.origin[1]) / m.resolution) * scale];
}
function toWorld(px, py) {
  const m = state.map;
  return [m.origin[0] + px / scale * m.resolution, m.origin[1] + (m.height - py / scale) * m.resolution];
}
function eventWorld(ev) {
  const rect = $("map").getBoundingClientRect();
  return toWorld(ev.clientX - rect.left, ev.clientY - rect.top);
}
function boxCorners(b) {
  const c = Math.cos(b.yaw || 0), s = Math.sin(b.yaw || 0), hl = b.length / 2, hw = b.width / 2;
  return [[-hl, -hw], [hl, -hw], [hl, hw], [-hl, hw]].map(([dx, dy]) => [b.x + c * dx - s * dy, b.y + s * dx + c * dy]);
}
const outline = (o) => (o.box ? boxCorners(o.box) : o.footprint).map(([x, y]) => toScreen(x, y).join(",")).join(" ");
function el(name, attrs) {
  const e = document.createElementNS(SVG, name);
  for (const k in attrs) e.setAttribute(k, attrs[k]);
  return e;
}

function drawGrid(svg) {  // a line every metre; a label every 1, 2, 5, ... m, at least 40 px apart
  const m = state.map, cells = 1 / m.resolution, W = m.width * scale, H = m.height * scale;
  const every = [1, 2, 5, 10, 20, 50, 100].find((k) => k * cells * scale >= 40) || 100;
  const label = (v, x, y) => {
    const t = el("text", {class: "gridlabel", x: x, y: y});
    t.textContent = `${v} m`;
    svg.appendChild(t);
  };
  for (let v = Math.ceil(m.origin[0]); v <= m.origin[0] + m.width * m.resolution; v++) {
    const [x] = toScreen(v, 0);
    svg.appendChild(el("line", {class: "grid", x1: x, y1: 0, x2: x, y2: H}));
    if (v % every === 0 && x > 20) label(v, x + 2, 10);  // clear of the y labels
  }
  for (let v = Math.ceil(m.origin[1]); v <= m.origin[1] + m.height * m.resolution; v++) {
    const [, y] = toScreen(0, v);
    svg.appendChild(el("line", {class: "grid", x1: 0, y1: y, x2: W, y2: y}));
    if (v % every === 0 && y > 20) label(v, 2, y - 2);  // clear of the x labels
  }
}

function labelPoint(pts) {  // inside the polygon: the middle of the widest run of the row through its mean
  // (the mean of an L-shaped room's corners can lie in the next room or on a door)
  const cy = pts.reduce((a, q) => a + q[1], 0) / pts.length;
  const xs = [];
  pts.forEach((p, k) => {
    const q = pts[(k + 1) % pts.length];
    if ((p[1] <= cy) !== (q[1] <= cy)) xs.push(p[0] + (cy - p[1]) / (q[1] - p[1]) * (q[0] - p[0]));
  });
  xs.sort((a, b) => a - b);
  let best = null;
  for (let k = 0; k + 1 < xs.length; k += 2) if (!best || xs[k + 1] - xs[k] > best[1] - best[0]) best = [xs[k], xs[k + 1]];
  return best ? [(best[0] + best[1]) / 2, cy] : [pts.reduce((a, q) => a + q[0], 0) / pts.length, cy];
}

function draw() {
  const svg = $("map"), m = state.map;
  svg.innerHTML = "";
  svg.setAttribute("width", m.width * scale);
  svg.setAttribute("height", m.height * scale);
  (state.world.rooms || []).forEach((room, i) => {
    const pts = room.polygon.map(([x, y]) => toScreen(x, y));
    const p = el("polygon", {class: "room" + (i === selected ? " selected" : ""), "data-index": i, "data-id": room.id,
                             points: pts.map((q) => q.join(",")).join(" "), fill: `hsl(${(i * 137) % 360},70%,55%)`});
    p.addEventListener("click", (ev) => {
      if (mode === "merge") { ev.stopPropagation(); mode = null; merge(selected, i); }
      else if (mode === null) { ev.stopPropagation(); pick(-1); select(i); }
    });
    svg.appendChild(p);
    const [cx, cy] = labelPoint(pts);
    const t = el("text", {class: "label", x: cx, y: cy});
    t.textContent = `${i + 1} ${room.type}`;
    svg.appendChild(t);
  });
  drawGrid(svg);  // over the rooms' colours, under the furniture
  (state.world.objects || []).forEach((o, i) => {
    const p = el("polygon", {class: "object" + (o.box ? "" : " footprint") + (i === picked ? " selected" : ""),
                             "data-index": i, "data-id": o.id, points: outline(o)});
    const title = el("title", {});
    title.textContent = `${o.id}: ${o.class}`;
    p.appendChild(title);
    p.addEventListener("pointerdown", (ev) => {
      if (mode !== null || ev.button !== 0) return;  // placing something: the click is for the map
      ev.preventDefault();
      document.activeElement.blur();  // a field being edited applies to the object it was for
      pick(i);
      drag = {el: $("map").querySelector(`polygon.object[data-index="${i}"]`), from: eventWorld(ev),
              orig: JSON.parse(JSON.stringify(state.world.objects[i])), moved: false};
    });
    svg.appendChild(p);
  });
  (state.world.rooms || []).forEach((room) => {
    if (!room.entrance) return;
    const [ex, ey] = toScreen(room.entrance[0], room.entrance[1]);
    svg.appendChild(el("circle", {class: "entrance", cx: ex, cy: ey, r: 4}));
  });
  if (state.world.home) {
    const [hx, hy] = toScreen(state.world.home.x, state.world.home.y);
    svg.appendChild(el("rect", {class: "home", x: hx - 4, y: hy - 4, width: 8, height: 8}));
    const yaw = state.world.home.yaw || 0;  // the heading: a line 16 px long (screen y points down)
    svg.appendChild(el("line", {class: "home-heading", x1: hx, y1: hy, x2: hx + 16 * Math.cos(yaw),
                                y2: hy - 16 * Math.sin(yaw)}));
  }
  $("home-yaw").disabled = !state.world.home;
  if (state.world.home && document.activeElement !== $("home-yaw")) {
    $("home-yaw").value = round((state.world.home.yaw || 0) / DEG, 1);
  }
}

function select(i) {
  selected = i;
  const room = state.world.rooms[i];
  $("room-id").textContent = i < 0 ? "(none)" : `${i + 1}: ${room.id}`;
  if (i >= 0) $("room-type").value = room.type;
  draw();
}

function pick(i) {  // select object i (-1: none); the furniture fields show it and edit it
  picked = i;
  const o = i < 0 ? null : state.world.objects[i];
  $("obj-id").textContent = o ? `${o.id}${o.box ? "" : " (footprint)"}` : "(none: the fields are the next new one's)";
  if (o) {
    $("obj-class").value = o.class;
    if (o.box) {
      $("obj-length").value = o.box.length;
      $("obj-width").value = o.box.width;
      $("obj-yaw").value = round((o.box.yaw || 0) / DEG, 1);
    }
  }
  for (const f of ["obj-length", "obj-width", "obj-yaw"]) $(f).disabled = !!o && !o.box;
  $("delete-object").disabled = !o;
  $("to-box").hidden = !o || !!o.box;
  draw();
}

function edited(text) {
  dirty = true;
  draw();
  check();
  say(text + " (not saved yet)");
}

// dragging an object: only its outline is redrawn while the pointer moves
function moved(o, dx, dy) {
  const c = JSON.parse(JSON.stringify(o));
  if (c.box) { c.box.x = round(o.box.x + dx); c.box.y = round(o.box.y + dy); }
  else c.footprint = o.footprint.map(([x, y]) => [round(x + dx), round(y + dy)]);
  return c;
}
window.addEventListener("pointermove", (ev) => {
  if (!drag) return;
  const [x, y] = eventWorld(ev);
  state.world.objects[picked] = moved(drag.orig, x - drag.from[0], y - drag.from[1]);
  drag.el.setAttribute("points", outline(state.world.objects[picked]));
  drag.moved = true;
});
const drop = () => {
  if (!drag) return;
  const was = drag;
  drag = null;
  if (was.moved) edited(`moved ${state.world.objects[picked].id}`);
};
window.addEventListener("pointerup", drop);
window.addEventListener("pointercancel", drop);

function applyFields() {  // the furniture fields -> the selected object
  if (picked < 0) return;
  const o = state.world.objects[picked];
  o.class = $("obj-class").value.trim();
  if (o.box) {
    o.box.length = +$("obj-length").value;
    o.box.width = +$("obj-width").value;
    const deg = +$("obj-yaw").value;  // the field shows 0.1°: the yaw changes only when the field does
    if (deg !== round((o.box.yaw || 0) / DEG, 1)) o.box.yaw = round(deg * DEG, 6);
  }
  edited(`changed ${o.id}`);
}
for (const f of ["obj-class", "obj-length", "obj-width", "obj-yaw"]) $(f).addEventListener("change", applyFields);

function rotate(deg) {
  const o = state.world.objects[picked];
  if (!o.box) { say("a footprint is not rotated: Convert to box first"); return; }
  let yaw = ((o.box.yaw || 0) / DEG + deg) % 360;
  if (yaw > 180) yaw -= 360;
  if (yaw <= -180) yaw += 360;
  $("obj-yaw").value = round(yaw, 1);
  applyFields();
}

function removePicked() {
  if (picked < 0) { say("select an object first"); return; }
  const [o] = state.world.objects.splice(picked, 1);
  pick(-1);
  edited(`deleted ${o.id}`);
}
$("delete-object").addEventListener("click", removePicked);

// the smallest box around a polygon: one of its sides lies along a line through two of the points
function footprintBox(pts) {
  let best = null;
  for (const [ax, ay] of pts) for (const [bx, by] of pts) {
    if (ax === bx && ay === by) continue;
    const t = Math.atan2(by - ay, bx - ax), c = Math.cos(t), s = Math.sin(t);
    const u = pts.map(([x, y]) => x * c + y * s), v = pts.map(([x, y]) => y * c - x * s);
    const [u0, u1, v0, v1] = [Math.min(...u), Math.max(...u), Math.min(...v), Math.max(...v)];
    if (best && (u1 - u0) * (v1 - v0) >= best.area - 1e-12) continue;
    const um = (u0 + u1) / 2, vm = (v0 + v1) / 2;
    best = {area: (u1 - u0) * (v1 - v0), x: um * c - vm * s, y: um * s + vm * c, yaw: t,
            length: u1 - u0, width: v1 - v0};
  }
  if (best.width > best.length) [best.length, best.width, best.yaw] = [best.width, best.length, best.yaw + Math.PI / 2];
  const k = best.length - best.width < 1e-9 ? 4 : 2;  // a box is the same turned by 180°, a square by 90°
  const yaw = Math.atan2(Math.sin(k * best.yaw), Math.cos(k * best.yaw)) / k;
  return {x: round(best.x), y: round(best.y), yaw: round(yaw, 6), length: round(best.length), width: round(best.width)};
}
$("to-box").addEventListener("click", () => {
  const o = state.world.objects[picked];
  o.box = footprintBox(o.footprint);
  delete o.footprint;
  pick(picked);
  edited(`${o.id} is now the box around its footprint`);
});

window.addEventListener("keydown", (ev) => {
  if (["INPUT", "TEXTAREA", "SELECT"].includes(document.activeElement.tagName)) return;  // typing in a field
  if (ev.key === "Escape") { mode = null; pick(-1); say("nothing selected"); return; }
  if (picked < 0 || ev.ctrlKey || ev.metaKey || ev.altKey) return;
  if (ev.key === "Delete" || ev.key === "Backspace") { ev.preventDefault(); removePicked(); }
  else if (ev.key === "r" || ev.key === "R") rotate(ev.shiftKey ? -15 : 15);
});

function options(id, names) {
  const list = $(id);
  list.replaceChildren(...names.map((v) => { const o = document.createElement("option"); o.value = v; return o; }));
}

async function load() {
  const r = await fetch("data", {cache: "no-store"});
  state = await r.json();
  const img = $("mapimg");
  scale = Math.max(1, 900 / state.map.width);  // the map about 900 px wide, a cell at least a pixel
  img.style.width = `${state.map.width * scale}px`;  // exactly the drawing's size (the scale may be fractional)
  img.style.height = `${state.map.height * scale}px`;
  const rooms = state.room_types || [], others = state.vocabulary.filter((v) => !rooms.includes(v));
  options("room-types", rooms.concat(others));  // the room types the priors know first
  options("classes", others);
  pick(-1);
  await check();
  say("loaded");
}

$("set-type").addEventListener("click", () => {
  if (selected < 0) { say("select a room first"); return; }
  state.world.rooms[selected].type = $("room-type").value.trim();
  edited("type set");
});
async function post(what, body) {
  const r = await fetch(what, {method: "POST", headers: {"Content-Type": "application/json"}, body: JSON.stringify(body)});
  return r.json();
}
async function check() {  // world check's findings for the page's document, after every edit
  const n = ++checks;
  const out = await post("check", {world: state.world});
  if (n !== checks) return;
  const lines = (out.errors || []).map((e) => "error: " + e).concat((out.warnings || []).map((w) => "warning: " + w));
  $("findings").textContent = lines.join("\n") || "no problems";
}
async function merge(a, b) {
  if (a < 0 || a === b) { say("select a room, then click another"); return; }
  const out = await post("merge", {world: state.world, a: a, b: b});
  if (!out.world) { say((out.errors || []).join("\n")); return; }
  state.world = out.world;
  select(b < a ? a - 1 : a);
  edited("rooms merged");
}
const arm = (m, text) => () => {
  if ((m === "entrance" || m === "merge") && selected < 0) { say("select a room first"); return; }
  mode = m;
  say(text);
};
$("add-object").addEventListener("click", arm("object", "click the new object's centre on the map"));
$("set-entrance").addEventListener("click", arm("entrance", "click the entrance in the room"));
$("set-home").addEventListener("click", arm("home", "click the robot's home"));
$("home-yaw").addEventListener("change", () => {  // degrees on the page, radians in world.yaml
  const deg = parseFloat($("home-yaw").value);
  if (!state.world.home || !Number.isFinite(deg)) { say("set home first, then its heading in degrees"); return; }
  state.world.home.yaw = round(deg * DEG, 6);
  edited("home heading set");
});
$("merge").addEventListener("click", arm("merge", "click the room to merge into the selected one"));
$("map").addEventListener("pointerdown", (ev) => {  // on no room and no object: nothing selected
  if (mode === null && ev.target === $("map")) pick(-1);
});
$("map").addEventListener("click", (ev) => {
  if (mode === null || mode === "merge") return;
  const m = mode;
  mode = null;
  const [x, y] = eventWorld(ev);
  if (m === "entrance") {
    state.world.rooms[selected].entrance = [round(x), round(y)];
    edited("entrance set");
    return;
  }
  if (m === "home") {
    state.world.home = {x: round(x), y: round(y), yaw: state.world.home ? state.world.home.yaw : 0.0};
    edited("home set");
    return;
  }
  const cls = $("obj-class").value.trim();
  const objects = state.world.objects = state.world.objects || [];
  const ids = new Set(objects.map((o) => o.id));
  let k = objects.length + 1, id;
  do { id = `${cls.replace(/\W+/g, "_")}_${k++}`; } while (ids.has(id));
  objects.push({id: id, class: cls, confidence: 1.0,
                box: {x: round(x), y: round(y), yaw: round($("obj-yaw").value * DEG, 6),
                      length: +$("obj-length").value, width: +$("obj-width").value}});
  pick(objects.length - 1);
  edited(`added ${id}`);
});
async function save(version) {  // saves over the file the page loaded (or, once asked, over what is there now)
  const r = await fetch("save", {method: "POST", headers: {"Content-Type": "application/json"},
                                  body: JSON.stringify({world: state.world, version: version})});
  const out = await r.json();
  if (r.status === 409 && confirm(out.errors.join("\n") + ".\nOverwrite it with this page's world?")) return save(out.version);
  if (out.saved) { state.version = out.version; dirty = false; }
  say(out.saved ? "saved" : "not saved:\n" + out.errors.join("\n"));
}
$("save").addEventListener("click", () => save(state.version));
window.addEventListener("beforeunload", (ev) => {  // leaving with edits not saved: the browser asks first
  if (dirty) { ev.preventDefault(); ev.returnValue = ""; }
});
load();
