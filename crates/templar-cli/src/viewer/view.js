"use strict";
// Replays the traced episodes in DATA: one panel per agent, all at the same time step.
const DATA = JSON.parse(document.getElementById("trace-data").textContent);
const PREDICATES = ["E", "N", "W", "S"];
const HIT_COLOURS = [null, "#222222", "#ff7f0e", "#d62728"];
const HIT_NAMES = ["", "wall", "own move", "struck"];
const PATH = "#1f5fbf";
const TRAIL = 15;
const STEPS_PER_SECOND = 10;
const lastStep = Math.max(...DATA.agents.map(a => a.steps));
let t = 0;
let playing = false;
let timer = null;

// World bounds, so every panel draws the same frame.
const xs = DATA.boundary.map(p => p[0]);
const ys = DATA.boundary.map(p => p[1]);
const bounds = { x0: Math.min(...xs), x1: Math.max(...xs), y0: Math.min(...ys), y1: Math.max(...ys) };

function fmt(x, digits) { return x === null || x === undefined ? "n/a" : Number(x).toFixed(digits); }

function el(tag, cls, parent) {
  const e = document.createElement(tag);
  if (cls) e.className = cls;
  if (parent) parent.appendChild(e);
  return e;
}

// Path length travelled up to step k (the page computes it from the positions it shows).
function lengths(agent) {
  const out = [0];
  for (let i = 1; i < agent.pos.length; i++) {
    const [ax, ay] = agent.pos[i - 1];
    const [bx, by] = agent.pos[i];
    out.push(out[i - 1] + Math.hypot(bx - ax, by - ay));
  }
  return out;
}

const panels = DATA.agents.map((agent, index) => {
  const root = el("div", "panel", document.getElementById("panels"));
  root.dataset.agent = agent.name;
  const title = el("h2", "", root);
  title.textContent = agent.name + "  ";
  const outcome = el("span", "", title);
  outcome.textContent = agent.success ? "reached the goal in " + agent.steps + " steps"
    : "did not reach the goal (" + agent.steps + "/" + agent.cap + " steps)";
  outcome.style.color = agent.success ? "#2c7a2c" : "#a33";
  if (agent.privileged) {
    const tag = el("span", "tag", title);
    tag.textContent = "privileged";
    tag.title = "given the true obstacle states";
  }
  const canvas = el("canvas", "world", root);
  const timeline = el("canvas", "timeline", root);
  timeline.addEventListener("click", e => {
    const rect = timeline.getBoundingClientRect();
    setStep(Math.round((e.clientX - rect.left) / rect.width * lastStep));
  });
  const info = el("div", "info", root);
  const glyph = el("div", "glyph", info);
  const facts = el("div", "facts", info);
  return { agent, index, root, canvas, timeline, glyph, facts, travelled: lengths(agent) };
});

function layout() {
  for (const p of panels) {
    const width = p.canvas.clientWidth;
    const aspect = (bounds.y1 - bounds.y0) / Math.max(1e-6, bounds.x1 - bounds.x0);
    const height = Math.min(Math.max(200, width * aspect), window.innerHeight - 330);
    const scale = window.devicePixelRatio || 1;
    p.canvas.style.height = height + "px";
    p.canvas.width = Math.round(width * scale);
    p.canvas.height = Math.round(height * scale);
    p.timeline.width = Math.round(p.timeline.clientWidth * scale);
    p.timeline.height = Math.round(14 * scale);
  }
  draw();
}

function frame(canvas) {
  const pad = 8 * (window.devicePixelRatio || 1);
  const w = canvas.width - 2 * pad;
  const h = canvas.height - 2 * pad;
  const s = Math.min(w / (bounds.x1 - bounds.x0), h / (bounds.y1 - bounds.y0));
  const ox = pad + (w - s * (bounds.x1 - bounds.x0)) / 2;
  const oy = pad + (h - s * (bounds.y1 - bounds.y0)) / 2;
  // North up: world y grows upwards, canvas y downwards.
  return { s, x: x => ox + (x - bounds.x0) * s, y: y => oy + (bounds.y1 - y) * s };
}

function polyline(ctx, f, points) {
  ctx.beginPath();
  points.forEach(([x, y], i) => (i ? ctx.lineTo(f.x(x), f.y(y)) : ctx.moveTo(f.x(x), f.y(y))));
  ctx.stroke();
}

function drawWorld(p, k) {
  const ctx = p.canvas.getContext("2d");
  const f = frame(p.canvas);
  const px = window.devicePixelRatio || 1;
  const agent = p.agent;
  ctx.clearRect(0, 0, p.canvas.width, p.canvas.height);
  ctx.fillStyle = "#ffffff";
  ctx.fillRect(0, 0, p.canvas.width, p.canvas.height);
  ctx.beginPath();
  DATA.boundary.forEach(([x, y], i) => (i ? ctx.lineTo(f.x(x), f.y(y)) : ctx.moveTo(f.x(x), f.y(y))));
  ctx.closePath();
  ctx.fillStyle = "#f4f1ea";
  ctx.fill();
  ctx.strokeStyle = "#222222";
  ctx.lineWidth = 3 * px;
  ctx.stroke();
  // Obstacles at step k with short trails.
  const tk = Math.min(k, DATA.obstacles.length - 1);
  DATA.radii.forEach((radius, i) => {
    const colour = DATA.colours[i];
    const trail = [];
    for (let j = Math.max(0, tk - TRAIL); j <= tk; j++) trail.push(DATA.obstacles[j][i]);
    ctx.setLineDash([3 * px, 2 * px]);
    ctx.strokeStyle = colour;
    ctx.lineWidth = 1.2 * px;
    polyline(ctx, f, trail);
    ctx.setLineDash([]);
    const [cx, cy] = DATA.obstacles[tk][i];
    ctx.beginPath();
    ctx.arc(f.x(cx), f.y(cy), radius * f.s, 0, 2 * Math.PI);
    ctx.globalAlpha = 0.55;
    ctx.fillStyle = colour;
    ctx.fill();
    ctx.globalAlpha = 1;
    ctx.lineWidth = px;
    ctx.stroke();
  });
  // Start and goal as in the static figures.
  ctx.beginPath();
  ctx.arc(f.x(DATA.start[0]), f.y(DATA.start[1]), 5 * px, 0, 2 * Math.PI);
  ctx.fillStyle = "#2ca02c";
  ctx.fill();
  ctx.strokeStyle = "black";
  ctx.lineWidth = px;
  ctx.stroke();
  const gx = f.x(DATA.goal[0]);
  const gy = f.y(DATA.goal[1]);
  ctx.lineWidth = 3 * px;
  ctx.beginPath();
  ctx.moveTo(gx - 6 * px, gy - 6 * px); ctx.lineTo(gx + 6 * px, gy + 6 * px);
  ctx.moveTo(gx - 6 * px, gy + 6 * px); ctx.lineTo(gx + 6 * px, gy - 6 * px);
  ctx.stroke();
  // The path so far, collisions on it, then the scan and the disc.
  ctx.strokeStyle = PATH;
  ctx.lineWidth = 2.2 * px;
  polyline(ctx, f, agent.pos.slice(0, k + 1));
  for (let j = 0; j < Math.min(k, agent.hit.length); j++) {
    if (!agent.hit[j]) continue;
    const [hx, hy] = agent.pos[j];
    ctx.fillStyle = HIT_COLOURS[agent.hit[j]];
    ctx.fillRect(f.x(hx) - 2 * px, f.y(hy) - 2 * px, 4 * px, 4 * px);
  }
  const [ax, ay] = agent.pos[k];
  const ranges = agent.ranges[Math.min(k, agent.ranges.length - 1)];
  if (ranges && k < agent.steps) {
    ctx.lineWidth = px;
    ranges.forEach((milli, i) => {
      const angle = 2 * Math.PI * i / ranges.length;
      const r = milli / 1000 * DATA.maxRange;
      const ex = ax + r * Math.cos(angle);
      const ey = ay + r * Math.sin(angle);
      ctx.strokeStyle = milli < 1000 ? "rgba(31,95,168,0.55)" : "rgba(76,155,232,0.25)";
      ctx.beginPath();
      ctx.moveTo(f.x(ax), f.y(ay));
      ctx.lineTo(f.x(ex), f.y(ey));
      ctx.stroke();
      if (milli < 1000) {
        ctx.fillStyle = "#1f5fa8";
        ctx.fillRect(f.x(ex) - 1.5 * px, f.y(ey) - 1.5 * px, 3 * px, 3 * px);
      }
    });
  }
  ctx.beginPath();
  ctx.arc(f.x(ax), f.y(ay), Math.max(3 * px, DATA.agentRadius * f.s), 0, 2 * Math.PI);
  ctx.globalAlpha = 0.8;
  ctx.fillStyle = PATH;
  ctx.fill();
  ctx.globalAlpha = 1;
  ctx.strokeStyle = "black";
  ctx.lineWidth = px;
  ctx.stroke();
  // The commanded heading.
  const action = agent.action[k];
  if (action && action[1] > 0) {
    const len = Math.max(14 * px, DATA.agentRadius * f.s * 2.5);
    ctx.strokeStyle = "black";
    ctx.lineWidth = 2 * px;
    ctx.beginPath();
    ctx.moveTo(f.x(ax), f.y(ay));
    ctx.lineTo(f.x(ax) + len * action[1] * Math.cos(action[0]), f.y(ay) - len * action[1] * Math.sin(action[0]));
    ctx.stroke();
  }
}

function drawTimeline(p, k) {
  const ctx = p.timeline.getContext("2d");
  const w = p.timeline.width;
  const h = p.timeline.height;
  const x = j => (lastStep ? j / lastStep : 0) * (w - 2) + 1;
  ctx.fillStyle = "#eeeeee";
  ctx.fillRect(0, 0, w, h);
  ctx.fillStyle = "#ffffff";
  ctx.fillRect(x(p.agent.steps), 0, w - x(p.agent.steps), h);
  p.agent.hit.forEach((code, j) => {
    if (!code) return;
    ctx.fillStyle = HIT_COLOURS[code];
    ctx.fillRect(x(j), 0, Math.max(1, x(1) - x(0)), h);
  });
  ctx.fillStyle = PATH;
  ctx.fillRect(x(k) - 1, 0, 3, h);
}

function describe(p, k) {
  const agent = p.agent;
  const decision = k < agent.steps ? agent.decision[k] : null;
  const action = k < agent.steps ? agent.action[k] : null;
  const hit = k < agent.steps ? agent.hit[k] : 0;
  const pos = agent.pos[k];
  const ds = p.root.dataset;
  ds.step = String(k);
  ds.x = String(pos[0]);
  ds.y = String(pos[1]);
  ds.landmark = decision && decision.l !== null ? String(decision.l) : "";
  ds.chosen = decision ? decision.c.join(",") : "";
  ds.mode = decision ? decision.m : "";
  p.glyph.innerHTML = decision && decision.l !== null && agent.glyphs[decision.l] ? agent.glyphs[decision.l] : "";
  const lines = [];
  if (decision && decision.l !== null) {
    lines.push('<span class="k">landmark</span> <b class="landmark">' + decision.l + "</b> " +
      '<span class="k">distance</span> ' + fmt(decision.d, 3) +
      (decision.f ? "" : ' <span class="unfamiliar">unfamiliar</span>'));
  } else if (decision && decision.m === "final") {
    lines.push('<span class="k">goal in sight: no context needed</span>');
  } else if (decision) {
    lines.push('<span class="k">no context identified</span>');
  } else if (k < agent.steps) {
    lines.push('<span class="k">no capabilities (baseline agent)</span>');
  } else {
    lines.push('<span class="k">episode over</span>');
  }
  if (decision) {
    const chosen = new Set(decision.c);
    const caps = decision.a.map(([c, pred, delta]) =>
      '<span class="cap' + (chosen.has(c) ? " on" : "") + '">' + PREDICATES[pred] + " c" + c +
      " &delta; " + fmt(delta, 2) + "</span>").join("");
    lines.push('<span class="k">applicable</span> ' + (caps || "none"));
    const how = { final: "final capability (goal in sight)", fallback: "guidance (no capability)",
      capability: "capability " + decision.c.join(""), simplex: "simplex {" + decision.c.join(", ") + "}" };
    lines.push('<span class="k">chosen</span> <span class="chosen">' + how[decision.m] + "</span>");
  }
  if (action) {
    const deg = ((action[0] * 180 / Math.PI) % 360 + 360) % 360;
    lines.push('<span class="k">action</span> heading ' + deg.toFixed(0) + "&deg; speed " + fmt(action[1], 2) +
      (hit ? ' <b style="color:' + HIT_COLOURS[hit] + '">collision: ' + HIT_NAMES[hit] + "</b>" : ""));
  }
  lines.push('<span class="k">L*</span> ' + fmt(agent.optimal, 2) + " m &middot; " +
    '<span class="k">L so far</span> ' + p.travelled[k].toFixed(2) + " m &middot; " +
    '<span class="k">final error</span> ' + (agent.error === null ? "n/a" : (100 * agent.error).toFixed(1) + "%"));
  lines.push('<span class="k">collisions</span> ' + agent.blocked + " blocked, " + agent.struck + " struck");
  p.facts.innerHTML = lines.join("<br>");
}

function draw() {
  for (const p of panels) {
    const k = Math.min(t, p.agent.steps);
    drawWorld(p, k);
    drawTimeline(p, k);
    describe(p, k);
  }
  document.body.dataset.step = String(t);
  document.getElementById("slider").value = String(t);
  document.getElementById("stepLabel").textContent = "t = " + t + " / " + lastStep;
}

function setStep(k) {
  t = Math.max(0, Math.min(lastStep, k | 0));
  draw();
}

function setPlaying(on) {
  playing = on;
  document.getElementById("play").innerHTML = on ? "&#10073;&#10073; pause" : "&#9654; play";
  if (timer !== null) clearInterval(timer);
  timer = null;
  if (on) {
    if (t >= lastStep) setStep(0);
    const speed = Number(document.getElementById("speed").value);
    timer = setInterval(() => {
      if (t >= lastStep) setPlaying(false);
      else setStep(t + 1);
    }, 1000 / (STEPS_PER_SECOND * speed));
  }
}

const slider = document.getElementById("slider");
slider.max = String(lastStep);
slider.addEventListener("input", () => setStep(Number(slider.value)));
document.getElementById("play").addEventListener("click", () => setPlaying(!playing));
document.getElementById("speed").addEventListener("change", () => { if (playing) setPlaying(true); });
document.addEventListener("keydown", e => {
  if (e.target && e.target.tagName === "SELECT") return;
  const jump = e.shiftKey ? 10 : 1;
  if (e.key === " ") { setPlaying(!playing); e.preventDefault(); }
  else if (e.key === "ArrowRight") { setStep(t + jump); e.preventDefault(); }
  else if (e.key === "ArrowLeft") { setStep(t - jump); e.preventDefault(); }
  else if (e.key === "Home") setStep(0);
  else if (e.key === "End") setStep(lastStep);
});
window.addEventListener("resize", layout);
layout();
// `#t=K` moves the slider to step K and `#play` presses play: links into an episode, and the
// browser tests' way in without a WebDriver.
const params = new URLSearchParams(location.hash.slice(1));
if (params.has("t")) {
  slider.value = params.get("t");
  slider.dispatchEvent(new Event("input"));
}
if (params.has("play")) document.getElementById("play").click();
document.body.dataset.ready = "true";
