// The live page of `uktool run --live`: follows the run's server-sent events (/events), draws the
// planned and odometry paths, each wheel's reference and measured rate and its PWM, shows lap
// progress, events and faults, and sends STOP (POST /stop). Hand-written, no libraries.
"use strict";

const COLOURS = {
  planned: "#9aa0a6",
  odometry: "#0066cc",
  robot: "#e8710a",
  left: "#7b1fa2",
  right: "#188038",
  grid: "#e0e0e0",
  text: "#5f6368",
};

// A measured rate is whole encoder counts per tick (0.014 m/s steps on the paper's robot): the
// page shows it averaged over this many seconds, as the report's figures do.
const SMOOTH_S = 0.1;

const run = { hello: null, samples: [], events: [], end: null, stopSent: false };
const $ = (id) => document.getElementById(id);
let drawPending = false;

// Start over from a `hello` (a new connection sends the whole run again).
function onHello(hello) {
  run.hello = hello;
  run.samples = [];
  run.events = [];
  run.end = null;
  $("mission").textContent = hello.mission;
  $("laps").textContent = hello.laps;
  $("ticks").textContent = hello.lap_ticks;
  $("port").textContent = hello.port || "";
  $("events").textContent = "";
  $("path").dataset.plannedPoints = hello.planned.x.length;
  scheduleDraw();
}

// New samples: the numbers now, and a redraw soon.
function onRows(rows) {
  for (const s of rows) run.samples.push(s);
  const last = run.samples[run.samples.length - 1];
  if (!last) return;
  $("lap").textContent = last.lap;
  $("tick").textContent = last.tick;
  $("time").textContent = last.t.toFixed(2);
  $("bar").value = run.hello ? Math.min(1, last.tick / run.hello.lap_ticks) : 0;
  const recent = run.samples.filter((v) => v.lap === last.lap && v.t > last.t - SMOOTH_S);
  for (const [side, k] of [["left", "l"], ["right", "r"]]) {
    const mean = recent.reduce((sum, v) => sum + v[k + "m"], 0) / recent.length;
    $(side + "-ref").textContent = last[k + "r"].toFixed(3) + " m/s";
    $(side + "-meas").textContent = mean.toFixed(3) + " m/s";
    $(side + "-pwm").textContent = last[k + "p"].toFixed(1) + " %";
  }
  setState(last.state + (last.flags ? " (" + last.flags + ")" : ""), last.state);
  scheduleDraw();
}

// Device events, newest first; a fault is shown in red.
function onEvents(events) {
  const list = $("events");
  for (const e of events) {
    run.events.push(e);
    const item = document.createElement("li");
    item.textContent = `${e.code} at tick ${e.tick}` + (e.faults ? `: ${e.faults}` : "");
    list.insertBefore(item, list.firstChild);
    if (e.faults) showFaults(e.faults);
  }
}

// The run has ended: say how, and STOP has nothing left to do.
function onEnd(end) {
  run.end = end;
  const box = $("outcome");
  const how = end.stop_clicked && end.outcome === "stopped" ? " (STOP on this page)" : "";
  box.textContent = `run ${end.outcome}${how}: ${end.rows} telemetry frames in ` +
    `${end.seconds.toFixed(1)} s`;
  box.className = end.outcome === "completed" ? "" : "bad";
  box.hidden = false;
  document.body.dataset.outcome = end.outcome;
  if (end.faults) showFaults(end.faults);
  setState("ended", "ENDED");
  $("stop").disabled = true;
  $("stop").textContent = end.outcome === "completed" ? "STOP" : "STOPPED";
}

function showFaults(names) {
  $("faults").textContent = names;
  $("faults").className = "bad";
}

function setState(text, name) {
  $("state").textContent = text;
  document.body.dataset.state = name;
}

function setConnection(text, name) {
  $("conn").textContent = text;
  document.body.dataset.connection = name;
}

// Ask uktool to stop the robot.
async function sendStop() {
  if (run.stopSent || run.end) return;
  run.stopSent = true;
  $("stop").disabled = true;
  $("stop").textContent = "STOPPING…";
  try {
    const reply = await fetch("/stop", { method: "POST", headers: { "X-Uktool-Stop": "1" } });
    if (reply.status !== 202 && reply.status !== 409) throw new Error(`HTTP ${reply.status}`);
  } catch (err) {
    run.stopSent = false;
    $("stop").disabled = false;
    $("stop").textContent = "STOP";
    setConnection("STOP did not reach uktool: press Ctrl-C in its terminal", "disconnected");
  }
}

function scheduleDraw() {
  if (drawPending) return;
  drawPending = true;
  setTimeout(() => {
    drawPending = false;
    drawPath();
    drawCharts();
  }, 50);
}

// A mapping of metres onto a canvas with equal scales, y up, around every given point.
function fitMetres(canvas, xs, ys) {
  let x0 = Infinity, x1 = -Infinity, y0 = Infinity, y1 = -Infinity;
  for (const v of xs) { x0 = Math.min(x0, v); x1 = Math.max(x1, v); }
  for (const v of ys) { y0 = Math.min(y0, v); y1 = Math.max(y1, v); }
  const span = Math.max(x1 - x0, y1 - y0, 0.2);
  const cx = (x0 + x1) / 2, cy = (y0 + y1) / 2, pad = 24;
  const scale = (Math.min(canvas.width, canvas.height) - 2 * pad) / span;
  return {
    scale,
    x: (v) => canvas.width / 2 + (v - cx) * scale,
    y: (v) => canvas.height / 2 - (v - cy) * scale,
  };
}

function polyline(ctx, xs, ys, map) {
  ctx.beginPath();
  for (let i = 0; i < xs.length; i++) {
    const px = map.x(xs[i]), py = map.y(ys[i]);
    if (i === 0) ctx.moveTo(px, py); else ctx.lineTo(px, py);
  }
  ctx.stroke();
}

// The planned path (dashed grey), the odometry so far (blue) and the robot (orange).
function drawPath() {
  const canvas = $("path"), ctx = canvas.getContext("2d");
  ctx.clearRect(0, 0, canvas.width, canvas.height);
  if (!run.hello) return;
  const p = run.hello.planned, s = run.samples;
  const odoX = [run.hello.start[0]].concat(s.map((v) => v.x));
  const odoY = [run.hello.start[1]].concat(s.map((v) => v.y));
  const map = fitMetres(canvas, p.x.concat(odoX), p.y.concat(odoY));
  drawScale(ctx, canvas, map);
  ctx.lineJoin = "round";
  ctx.setLineDash([6, 4]);
  ctx.strokeStyle = COLOURS.planned;
  ctx.lineWidth = 2;
  polyline(ctx, p.x, p.y, map);
  ctx.setLineDash([]);
  ctx.strokeStyle = COLOURS.odometry;
  ctx.lineWidth = 3;
  polyline(ctx, odoX, odoY, map);
  const last = s[s.length - 1];
  if (last) drawRobot(ctx, map, last);
  canvas.dataset.drawnPoints = s.length;
  canvas.dataset.drawnTicks = last ? last.tick : 0;
  canvas.dataset.drawnLap = last ? last.lap : 0;
}

// A 10 cm scale bar in the corner.
function drawScale(ctx, canvas, map) {
  const len = 0.1 * map.scale, y = canvas.height - 10;
  ctx.strokeStyle = COLOURS.text;
  ctx.lineWidth = 1;
  ctx.beginPath();
  ctx.moveTo(10, y);
  ctx.lineTo(10 + len, y);
  ctx.stroke();
  ctx.fillStyle = COLOURS.text;
  ctx.font = "11px system-ui, sans-serif";
  ctx.fillText("10 cm", 14 + len, y + 4);
}

// The robot as a triangle pointing along its heading.
function drawRobot(ctx, map, s) {
  const x = map.x(s.x), y = map.y(s.y), c = Math.cos(s.h), n = Math.sin(s.h);
  ctx.fillStyle = COLOURS.robot;
  ctx.beginPath();
  ctx.moveTo(x + 12 * c, y - 12 * n);
  ctx.lineTo(x - 7 * c - 6 * n, y + 7 * n - 6 * c);
  ctx.lineTo(x - 7 * c + 6 * n, y + 7 * n + 6 * c);
  ctx.closePath();
  ctx.fill();
}

// The current lap's wheel rates (reference dashed, measured solid) and PWM.
function drawCharts() {
  if (!run.hello || run.samples.length === 0) return;
  const lap = run.samples[run.samples.length - 1].lap;
  const s = run.samples.filter((v) => v.lap === lap);
  const tEnd = Math.max(run.hello.lap_ticks * run.hello.period_s, s[s.length - 1].t);
  const t = s.map((v) => v.t);
  chart($("rates"), t, tEnd, [
    [s.map((v) => v.lr), COLOURS.left, true],
    [s.map((v) => v.rr), COLOURS.right, true],
    [movingMean(t, s.map((v) => v.lm), SMOOTH_S), COLOURS.left, false],
    [movingMean(t, s.map((v) => v.rm), SMOOTH_S), COLOURS.right, false],
  ], 3);
  chart($("pwm"), t, tEnd, [
    [s.map((v) => v.lp), COLOURS.left, false],
    [s.map((v) => v.rp), COLOURS.right, false],
  ], 0);
}

// The mean of ys over the `window` seconds up to each time (times increasing).
function movingMean(t, ys, window) {
  const out = new Array(ys.length);
  let first = 0, sum = 0;
  for (let i = 0; i < ys.length; i++) {
    sum += ys[i];
    while (t[first] <= t[i] - window) sum -= ys[first++];
    out[i] = sum / (i - first + 1);
  }
  return out;
}

// Lines over 0..tEnd on a canvas, the y range around every value and zero.
function chart(canvas, t, tEnd, series, digits) {
  const ctx = canvas.getContext("2d"), w = canvas.width, h = canvas.height;
  const left = 48, bottom = 18, top = 8;
  ctx.clearRect(0, 0, w, h);
  let lo = 0, hi = 0;
  for (const [ys] of series) for (const v of ys) { lo = Math.min(lo, v); hi = Math.max(hi, v); }
  const pad = 0.1 * (hi - lo || 1);
  lo -= pad; hi += pad;
  const X = (v) => left + (v / tEnd) * (w - left - 6);
  const Y = (v) => top + (hi - v) / (hi - lo) * (h - top - bottom);
  ctx.strokeStyle = COLOURS.grid;
  ctx.lineWidth = 1;
  ctx.beginPath();
  ctx.moveTo(left, Y(0)); ctx.lineTo(w, Y(0));
  ctx.moveTo(left, top); ctx.lineTo(left, h - bottom);
  ctx.stroke();
  ctx.fillStyle = COLOURS.text;
  ctx.font = "11px system-ui, sans-serif";
  ctx.fillText(hi.toFixed(digits), 2, top + 8);
  ctx.fillText(lo.toFixed(digits), 2, h - bottom);
  ctx.fillText("0", left - 10, Y(0) + 4);
  ctx.fillText(`${tEnd.toFixed(1)} s`, w - 40, h - 4);
  for (const [ys, colour, dashed] of series) {
    ctx.setLineDash(dashed ? [5, 3] : []);
    ctx.strokeStyle = colour;
    ctx.lineWidth = dashed ? 2 : 1.5;
    ctx.beginPath();
    ys.forEach((v, i) => (i === 0 ? ctx.moveTo(X(t[i]), Y(v)) : ctx.lineTo(X(t[i]), Y(v))));
    ctx.stroke();
  }
  ctx.setLineDash([]);
}

// Follow the run; when uktool goes away the page keeps what it has and says so.
function connect() {
  const source = new EventSource("/events");
  source.onopen = () => setConnection("live", "live");
  source.addEventListener("hello", (e) => onHello(JSON.parse(e.data)));
  source.addEventListener("rows", (e) => onRows(JSON.parse(e.data)));
  source.addEventListener("events", (e) => onEvents(JSON.parse(e.data)));
  source.addEventListener("end", (e) => onEnd(JSON.parse(e.data)));
  source.onerror = () => {
    if (run.end) {
      source.close();  // the run is over and uktool has exited: nothing more will come
      setConnection("disconnected: uktool has exited", "disconnected");
    } else {
      setConnection("disconnected: no contact with uktool (retrying)", "disconnected");
    }
  };
}

$("stop").addEventListener("click", sendStop);
document.addEventListener("keydown", (e) => { if (e.key === "Escape") sendStop(); });
connect();
