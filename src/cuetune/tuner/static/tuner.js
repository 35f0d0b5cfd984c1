// cuetune tuner page: draws what the JSON API returns; computes no metric of its own.
// Every number shown comes from POST /api/assess (the functions of `cuetune assess --json`).
"use strict";

const AXES = ["surge", "sway", "heave", "roll", "pitch", "yaw"];
const KINDS = ["displacement", "velocity", "acceleration"];
const POINTS = 800;  // per signal: more than the plots' pixels
const COLORS = { aircraft: "#1f4e9c", simulator: "#d9730d", red: "#c62828", amber: "#f0a500",
  ok: "#4a7fb5", grid: "#e3e7ed", text: "#33415a" };
const AXIS_COLORS = { surge: "#1f77b4", sway: "#2ca02c", heave: "#9467bd", roll: "#d62728",
  pitch: "#ff7f0e", yaw: "#8c564b" };

const S = {
  info: null, mts: null, committed: null, past: [], future: [], record: 0,
  last: null, inflight: false, pending: false, tInput: null, plots: [], plotRecord: -1,
  timeIndex: 0, playing: false, view: { az: -0.75, el: 0.42 }, optTimer: null,
};
window.cuetuneTimings = [];

const $ = (id) => document.getElementById(id);
const el = (tag, attrs = {}, ...kids) => {
  const e = document.createElement(tag);
  for (const [k, v] of Object.entries(attrs)) {
    if (k === "class") e.className = v; else if (k === "text") e.textContent = v;
    else e.setAttribute(k, v);
  }
  for (const k of kids) e.append(k);
  return e;
};
const fmt = (v, nd) => (v === null || v === undefined || !isFinite(v)) ? "n/a" : v.toFixed(nd);
const round4 = (v) => Number(Number(v).toPrecision(4));

function status(text, error = false) {
  const s = $("status");
  s.textContent = text;
  s.classList.toggle("error", error);
}

// the session token the server wrote into the page: every POST sends it (server.py)
const TOKEN = document.querySelector('meta[name="cuetune-token"]').content;

async function api(method, path, body) {
  const opts = { method, headers: {} };
  if (method !== "GET") {
    opts.headers["X-Cuetune-Token"] = TOKEN;
    opts.headers["Content-Type"] = "application/json";
    opts.body = JSON.stringify(body === undefined ? {} : body);
  }
  const r = await fetch(path, opts);
  const data = await r.json();
  if (!r.ok) throw new Error(data.error || `${method} ${path}: HTTP ${r.status}`);
  return data;
}

// ----- the MTS object (the TOML file's structure) ------------------------------------------
function isFamily() { return S.info.family && S.info.family !== "cwa"; }
function coefPath(name) {            // "surge.k" -> ["translational", "surge", "k"]
  if (isFamily()) return ["parameters", name];   // a motion drive family's parameter
  const [ch, c] = name.split(".");
  const ch_ = S.info.channels;
  if (ch_.translational.includes(ch)) return ["translational", ch, c];
  if (ch_.rotational.includes(ch)) return ["rotational", ch, c];
  return ["tilt", ch.replace("tilt_", ""), c];
}
function getPath(obj, path) { return path.reduce((o, k) => o[k], obj); }
function setPath(obj, path, v) { getPath(obj, path.slice(0, -1))[path[path.length - 1]] = v; }
function boundsOf(name) {
  const b = (S.mts.bounds || {})[name];
  return b ? { min: b[0], max: b[1] } : S.info.default_bounds[name];
}

// ----- controls ----------------------------------------------------------------------------
function sliderToValue(p, b, log) {
  const f = p / 1000;
  if (log && b.min > 0) return Math.exp(Math.log(b.min) + f * (Math.log(b.max) - Math.log(b.min)));
  return b.min + f * (b.max - b.min);
}
function valueToSlider(v, b, log) {
  let f = (log && b.min > 0 && v > 0)
    ? (Math.log(v) - Math.log(b.min)) / (Math.log(b.max) - Math.log(b.min))
    : (v - b.min) / (b.max - b.min || 1);
  return Math.round(1000 * Math.min(1, Math.max(0, f)));
}

function buildControls() {
  const box = $("coefficients");
  box.replaceChildren();
  if (isFamily()) {               // the family's own parameters (SPECS), nothing fixed
    box.append(el("h3", { text: `Parameters of the ${S.info.family} family` }));
    for (const t of S.info.tuned) box.append(coefRow(t.name));
    return;
  }
  const groups = [["Translational high-pass (on specific force)", "translational"],
    ["Rotational high-pass (on Euler-angle rates)", "rotational"],
    ["Tilt coordination low-pass", "tilt"]];
  for (const [title, group] of groups) {
    box.append(el("h3", { text: title }));
    for (const ch of S.info.channels[group]) {
      for (const c of ["k", "wn"]) box.append(coefRow(`${ch}.${c}`));
      const fixed = el("div", { class: "fixed" });
      fixed.append(fixedInput(`${ch}.zeta`, "ζ", coefPath(`${ch}.zeta`), "zeta"));
      if (group !== "tilt") fixed.append(fixedInput(`${ch}.wb`, "ω_b", coefPath(`${ch}.wb`), "wb"));
      box.append(fixed);
    }
  }
  const tl = el("div", { class: "fixed" });
  tl.append(fixedInput("tilt.rate_limit_deg_s", "tilt rate limit [deg/s]",
    ["tilt", "rate_limit_deg_s"], "rate_limit_deg_s"));
  tl.append(fixedInput("tilt.accel_limit_deg_s2", "tilt accel. limit [deg/s²]",
    ["tilt", "accel_limit_deg_s2"], "accel_limit_deg_s2"));
  box.append(tl);
  box.append(el("h3", { text: "Input limiters (before the filters)" }));
  const en = el("input", { type: "checkbox", id: "lim-enabled" });
  en.addEventListener("change", () => { S.mts.limits.enabled = en.checked; changed(true); });
  box.append(el("label", { class: "fixed" }, en, " limiters enabled"));
  for (const [i, axis] of AXES.entries()) box.append(limiterRow(axis, i < 3));
}

function coefRow(name) {
  const t = S.info.tuned.find((x) => x.name === name);
  const row = el("div", { class: "coef", id: `row-${name}` });
  const slider = el("input", { type: "range", min: "0", max: "1000", step: "1",
    id: `sl-${name}`, "aria-label": `${name} slider` });
  const num = el("input", { type: "number", step: "any", id: `ctl-${name}`,
    "aria-label": name });
  const label = isFamily() ? name
    : name.replace("tilt_", "tilt ").replace(".wn", " ωn").replace(".k", " k");
  const tip = (t.unit ? `${name} [${t.unit}]` : name) + (t.description ? `: ${t.description}` : "");
  row.append(el("span", { text: label, title: tip }), slider, num);
  slider.addEventListener("input", () => {
    const v = round4(sliderToValue(+slider.value, boundsOf(name), t.log));
    setPath(S.mts, coefPath(name), v);
    num.value = v;
    markOut(name);
    changed(false);
  });
  slider.addEventListener("change", () => commit());
  num.addEventListener("change", () => {
    const v = parseFloat(num.value);
    if (!isFinite(v)) { refreshControls(); return; }
    setPath(S.mts, coefPath(name), v);
    slider.value = valueToSlider(v, boundsOf(name), t.log);
    markOut(name);
    changed(true);
  });
  return row;
}

function markOut(name) {
  const v = getPath(S.mts, coefPath(name)), b = boundsOf(name);
  $(`row-${name}`).classList.toggle("out", v < b.min || v > b.max);
  $(`row-${name}`).title = `optimiser bounds [${b.min}, ${b.max}]` +
    ((v < b.min || v > b.max) ? ": outside" : "");
}

function fixedInput(id, label, path, kind) {
  const b = S.info.fixed_bounds[kind];
  const inp = el("input", { type: "number", step: "any", min: String(b[0]), max: String(b[1]),
    id: `ctl-${id}`, "aria-label": id });
  inp.dataset.path = JSON.stringify(path);
  inp.addEventListener("change", () => {
    const v = parseFloat(inp.value);
    if (!isFinite(v)) { refreshControls(); return; }
    setPath(S.mts, path, v);
    changed(true);
  });
  return el("label", {}, `${label} `, inp);
}

function limiterRow(axis, lin) {
  const key = lin ? "level_m_s2" : "level_deg_s";
  const kind = el("select", { id: `lim-${axis}-kind`, "aria-label": `${axis} limiter` });
  for (const k of ["none", "hard", "smooth"]) kind.append(el("option", { value: k, text: k }));
  const b = S.info.fixed_bounds[key];
  const level = el("input", { type: "number", step: "any", min: String(b[0]), max: String(b[1]),
    id: `lim-${axis}-level`, "aria-label": `${axis} limiter level` });
  const update = () => {
    const k = kind.value, v = parseFloat(level.value);
    if (k === "none" && !isFinite(v)) S.mts.limits[axis] = null;
    else {
      const lv = isFinite(v) ? v : (lin ? 4.0 : 20.0);
      S.mts.limits[axis] = { kind: k, level_m_s2: lin ? lv : null, level_deg_s: lin ? null : lv };
    }
    refreshControls();
    changed(true);
  };
  kind.addEventListener("change", update);
  level.addEventListener("change", update);
  return el("div", { class: "fixed" }, el("span", { text: axis }), kind,
    el("label", {}, `level [${lin ? "m/s²" : "deg/s"}] `, level));
}

function refreshControls() {
  $("mts-name").value = S.mts.name;
  for (const t of S.info.tuned) {
    const v = getPath(S.mts, coefPath(t.name));
    $(`ctl-${t.name}`).value = v;
    $(`sl-${t.name}`).value = valueToSlider(v, boundsOf(t.name), t.log);
    markOut(t.name);
  }
  for (const inp of document.querySelectorAll("#coefficients input[data-path]")) {
    inp.value = getPath(S.mts, JSON.parse(inp.dataset.path));
  }
  if (!isFamily()) {
    $("lim-enabled").checked = S.mts.limits.enabled;
    for (const [i, axis] of AXES.entries()) {
      const lim = S.mts.limits[axis];
      $(`lim-${axis}-kind`).value = lim ? lim.kind : "none";
      $(`lim-${axis}-level`).value = lim ? (i < 3 ? lim.level_m_s2 : lim.level_deg_s) ?? "" : "";
    }
  }
  $("undo").disabled = S.past.length === 0;
  $("redo").disabled = S.future.length === 0;
}

// ----- history -----------------------------------------------------------------------------
function commit() {
  const now = JSON.stringify(S.mts);
  if (now === S.committed) return;
  S.past.push(S.committed);
  S.committed = now;
  S.future = [];
  refreshControls();
}
function setMts(mts, record = true) {
  if (record) { S.mts = mts; commit(); } else S.mts = mts;
  refreshControls();
  requestAssess();
}
function undo() {
  if (!S.past.length) return;
  S.future.push(S.committed);
  S.committed = S.past.pop();
  setMts(JSON.parse(S.committed), false);
}
function redo() {
  if (!S.future.length) return;
  S.past.push(S.committed);
  S.committed = S.future.pop();
  setMts(JSON.parse(S.committed), false);
}
function changed(doCommit) {
  if (S.tInput === null) S.tInput = performance.now();
  if (doCommit) commit();
  requestAssess();
}

// ----- assessment round trip ---------------------------------------------------------------
function requestAssess() {
  if (S.tInput === null) S.tInput = performance.now();
  if (S.inflight) { S.pending = true; return; }
  S.inflight = true;
  const t0 = S.tInput;
  S.tInput = null;
  const body = { mts: S.mts, view: { record: S.record, points: POINTS } };
  api("POST", "/api/assess", body).then((res) => {
    S.last = res;
    const tr = performance.now();
    const netMs = tr - t0;
    render();
    const renderMs = performance.now() - tr;
    requestAnimationFrame(() => {
      const ms = performance.now() - t0;
      window.cuetuneTimings.push({ total_ms: ms, server_ms: res.server_ms, response_ms: netMs,
        render_ms: renderMs });
      status(`updated in ${ms.toFixed(0)} ms (server ${res.server_ms.toFixed(0)} ms)`);
    });
  }).catch((err) => status(err.message, true)).finally(() => {
    S.inflight = false;
    if (S.pending) { S.pending = false; requestAssess(); }
  });
}

function render() {
  renderSummary();
  renderAxes();
  renderPlots();
  drawBars();
  drawSinacori();
  setupTime();
  drawHexapod();
}

function cmpClass(cur, start, lowerIsBetter = true) {
  if (cur === null || start === null || Math.abs(cur - start) < 1e-9) return "";
  return ((cur < start) === lowerIsBetter) ? "better" : "worse";
}

// a VMPE is only "better" when the run stays inside the limits: an MTS that exceeds them
// is shown red (and says so) whatever its VMPE, never green
function vmpeClass(cur, start, within) {
  return within ? cmpClass(cur, start) : "bad";
}

function renderSummary() {
  const t = $("summary"), res = S.last, st = S.info.start_result;
  t.replaceChildren(el("tr", {}, ...["record", "VMPE %", "start", "mean ρ", "start",
    "max stroke %", "limits"].map((h) => el("th", { text: h }))));
  res.records.forEach((d, i) => {
    const s = st.records[i];
    const ok = d.within_limits;
    const vm = el("td", { id: `vmpe-${i}`, text: fmt(d.vmpe_nrmse_percent, 2),
      class: vmpeClass(d.vmpe_nrmse_percent, s.vmpe_nrmse_percent, ok) });
    if (!ok) vm.title = "limits EXCEEDED: this VMPE is not attainable on the platform";
    vm.dataset.value = String(d.vmpe_nrmse_percent);
    t.append(el("tr", {}, el("td", { text: d.record.name }), vm,
      el("td", { class: "start", text: fmt(s.vmpe_nrmse_percent, 2) }),
      el("td", { id: `rho-${i}`, text: fmt(d.correlation_mean, 3),
        class: cmpClass(d.correlation_mean, s.correlation_mean, false) }),
      el("td", { class: "start", text: fmt(s.correlation_mean, 3) }),
      el("td", { text: fmt(d.actuators.max_stroke_use_percent, 1),
        class: d.actuators.max_stroke_use_percent > 100 ? "bad" : "" }),
      el("td", { text: ok ? "inside" : "EXCEEDED", class: ok ? "ok" : "bad" })));
  });
  const allOk = res.records.every((d) => d.within_limits);
  const mean = el("td", { id: "vmpe-mean", text: fmt(res.robust_mean_vmpe_nrmse_percent, 2),
    class: vmpeClass(res.robust_mean_vmpe_nrmse_percent, st.robust_mean_vmpe_nrmse_percent,
      allOk) });
  if (!allOk) mean.title = "limits EXCEEDED on at least one record";
  mean.dataset.value = String(res.robust_mean_vmpe_nrmse_percent);
  t.append(el("tr", { class: "mean" }, el("td", { text: "mean of the records" }), mean,
    el("td", { class: "start", text: fmt(st.robust_mean_vmpe_nrmse_percent, 2) }),
    el("td", {}), el("td", {}), el("td", {}), el("td", {})));
}

function renderAxes() {
  const t = $("axes-table"), d = S.last.records[S.record], s = S.info.start_result.records[S.record];
  t.replaceChildren(el("tr", {}, ...["axis [unit]", "RMSE", "start", "NRMSE %", "start", "ρ",
    "start", "> thr. [s]"].map((h) => el("th", { text: h }))));
  for (const a of AXES) {
    const v = d.axes[a], w = s.axes[a];
    const label = `${a} [${v.rmse_unit}]` + (v.in_vmpe ? "" : " (not in VMPE)");
    t.append(el("tr", {}, el("td", { text: label }),
      el("td", { id: `rmse-${a}`, text: fmt(v.rmse, 4), class: cmpClass(v.rmse, w.rmse) }),
      el("td", { class: "start", text: fmt(w.rmse, 4) }),
      el("td", { id: `nrmse-${a}`, text: fmt(v.nrmse_percent, 2),
        class: cmpClass(v.nrmse_percent, w.nrmse_percent) }),
      el("td", { class: "start", text: fmt(w.nrmse_percent, 2) }),
      el("td", { id: `corr-${a}`, text: fmt(v.correlation, 3),
        class: cmpClass(v.correlation, w.correlation, false) }),
      el("td", { class: "start", text: fmt(w.correlation, 3) }),
      el("td", { text: fmt(v.time_above_threshold_s, 1) })));
  }
  t.append(el("tr", { class: "mean" }, el("td", { text: "VMPE (Eqn 14)" }), el("td", {}),
    el("td", {}),
    el("td", { id: "axes-vmpe", text: fmt(d.vmpe_nrmse_percent, 2),
      class: d.within_limits ? "" : "bad" }),
    el("td", { class: "start", text: fmt(s.vmpe_nrmse_percent, 2) }),
    el("td", { text: fmt(d.correlation_mean, 3) }),
    el("td", { class: "start", text: fmt(s.correlation_mean, 3) }), el("td", {})));
}

// ----- perceived motion (uPlot) ------------------------------------------------------------
function plotData(a) {
  const v = S.last.view, thr = S.last.records[S.record].axes[a].threshold;
  const ac = v.perceived[a].aircraft, sim = v.perceived[a].simulator;
  const hi = ac.map((x) => x + thr), lo = ac.map((x) => x - thr);
  // the error beyond the threshold band: simulator where it leaves the band, else the edge
  const over = sim.map((x, i) => Math.max(x, hi[i]));
  const under = sim.map((x, i) => Math.min(x, lo[i]));
  return [v.t, ac, sim, hi, lo, over, under];
}

function renderPlots() {
  const box = $("plots");
  if (S.plotRecord !== S.record || !S.plots.length) {
    for (const p of S.plots) p.destroy();
    box.replaceChildren();
    S.plots = [];
    const cols = box.clientWidth >= 720 ? 2 : 1;     // two plots a row where they fit
    box.style.gridTemplateColumns = `repeat(${cols}, minmax(0, 1fr))`;
    const width = Math.max(300, Math.floor((box.clientWidth - 6 * (cols - 1)) / cols));
    for (const [i, a] of AXES.entries()) {
      const unit = i < 3 ? "m/s²" : "deg/s";
      // heave: the change from the 1 g perceived level, as in the report (session.py)
      const what = a === "heave" ? "specific force, change from 1 g"
        : i < 3 ? "specific force" : "angular rate";
      const div = el("div", { class: "plot", id: `plot-${a}` });
      box.append(div);
      const hidden = { show: true, stroke: "transparent", width: 0, points: { show: false } };
      const opts = {
        width, height: 185, title: `${a} (${what}, ${unit})`,
        cursor: { drag: { x: true, y: false } },
        legend: { show: false },
        scales: { x: { time: false } },
        axes: [{ label: "t [s]", size: 36, labelSize: 14 }, { size: 54 }],
        series: [
          { label: "t", value: (u, v) => v == null ? "" : v.toFixed(2) },
          { label: "aircraft", stroke: COLORS.aircraft, width: 1.5 },
          { label: "simulator", stroke: COLORS.simulator, width: 1.5 },
          { ...hidden, label: "+thr", stroke: "#b5bcc6", width: 0.5 },
          { ...hidden, label: "−thr", stroke: "#b5bcc6", width: 0.5 },
          { ...hidden, label: "over", show: true },
          { ...hidden, label: "under", show: true },
        ],
        hooks: { draw: [drawTimeMarker] },
        bands: [
          { series: [3, 4], fill: "rgba(120,130,145,0.18)" },
          { series: [5, 3], fill: "rgba(198,40,40,0.35)" },
          { series: [4, 6], fill: "rgba(198,40,40,0.35)" },
        ],
      };
      const p = new uPlot(opts, plotData(a), div);
      // a click (not a drag-zoom) puts the hexapod at that time
      let down = null;
      p.over.addEventListener("mousedown", (e) => { down = [e.clientX, e.clientY]; });
      p.over.addEventListener("click", (e) => {
        if (!down || Math.hypot(e.clientX - down[0], e.clientY - down[1]) > 3) return;
        if (p.cursor.idx === null || p.cursor.idx === undefined) return;
        setTime(p.cursor.idx);
      });
      S.plots.push(p);
    }
    S.plotRecord = S.record;
  } else {
    AXES.forEach((a, i) => S.plots[i].setData(plotData(a)));
  }
}

function drawTimeMarker(u) {     // the hexapod's time as a vertical line on every plot
  if (!S.last) return;
  const x = u.valToPos(S.last.view.t[S.timeIndex], "x", true);
  if (x < u.bbox.left || x > u.bbox.left + u.bbox.width) return;
  const g = u.ctx;
  g.save();
  g.strokeStyle = "rgba(31,45,61,0.7)";
  g.lineWidth = 1;
  g.setLineDash([4, 3]);
  g.beginPath(); g.moveTo(x, u.bbox.top); g.lineTo(x, u.bbox.top + u.bbox.height); g.stroke();
  g.restore();
}

function setTime(i) {
  S.timeIndex = i;
  $("time").value = String(i);
  drawHexapod();
  for (const p of S.plots) p.redraw(false);
}

// ----- platform use bars -------------------------------------------------------------------
function useColor(v) { return v > 100 ? COLORS.red : v > 90 ? COLORS.amber : COLORS.ok; }

function drawBars() {
  const c = $("bars"), g = c.getContext("2d"), d = S.last.records[S.record];
  const s = S.info.start_result.records[S.record];
  const W = c.width, H = c.height;
  g.clearRect(0, 0, W, H);
  const rows = [];
  for (const dof of AXES) for (const k of KINDS) {
    rows.push({ label: `${dof} ${k.slice(0, 3)}.`, v: d.envelope[dof][`${k}_use_percent`],
      s: s.envelope[dof][`${k}_use_percent`] });
  }
  d.actuators.stroke_use_percent.forEach((v, i) =>
    rows.push({ label: `leg ${i + 1} stroke`, v, s: s.actuators.stroke_use_percent[i] }));
  const left = 92, right = 44, top = 6, bottom = 18;
  const vmax = Math.max(120, ...rows.map((r) => r.v ?? 0));
  const x = (v) => left + (W - left - right) * Math.min(v, vmax) / vmax;
  const h = (H - top - bottom) / rows.length;
  g.font = "10px system-ui, sans-serif";
  g.textBaseline = "middle";
  for (const pct of [0, 50, 90, 100]) {
    g.strokeStyle = pct === 100 ? COLORS.red : pct === 90 ? COLORS.amber : COLORS.grid;
    g.lineWidth = pct >= 90 ? 1 : 0.7;
    g.beginPath(); g.moveTo(x(pct), top); g.lineTo(x(pct), H - bottom); g.stroke();
    g.fillStyle = COLORS.text;
    g.textAlign = "center";
    g.fillText(`${pct}`, x(pct), H - bottom / 2);
  }
  rows.forEach((r, i) => {
    const y = top + i * h;
    g.fillStyle = COLORS.text;
    g.textAlign = "right";
    g.fillText(r.label, left - 4, y + h / 2);
    if (r.v === null) { g.textAlign = "left"; g.fillText("n/a", left + 2, y + h / 2); return; }
    g.fillStyle = useColor(r.v);
    g.fillRect(left, y + 1.5, x(r.v) - left, h - 3);
    if (r.s !== null) {           // the start MTS's use: a black tick
      g.strokeStyle = "#000"; g.lineWidth = 1.2;
      g.beginPath(); g.moveTo(x(r.s), y + 0.5); g.lineTo(x(r.s), y + h - 0.5); g.stroke();
    }
    g.fillStyle = r.v > 100 ? COLORS.red : COLORS.text;
    g.textAlign = "left";
    g.fillText(`${r.v.toFixed(0)}`, x(r.v) + 3, y + h / 2);
  });
}

// ----- Sinacori chart ----------------------------------------------------------------------
function drawSinacori() {
  const c = $("sinacori"), g = c.getContext("2d"), W = c.width, H = c.height;
  const reg = S.info.sinacori_regions, cur = S.last.sinacori, st = S.info.start_result.sinacori;
  if (isFamily()) {               // no 1 rad/s filter gain is defined for every family
    g.clearRect(0, 0, W, H);
    g.font = "12px system-ui, sans-serif"; g.fillStyle = COLORS.text; g.textAlign = "center";
    g.fillText(`no Sinacori points for the ${S.info.family} family (not a set of linear filters)`,
      W / 2, H / 2);
    return;
  }
  const L = 48, R = 12, T = 10, B = 34, PMAX = 120, GMAX = 1.2;
  const X = (p) => L + (W - L - R) * Math.max(0, Math.min(PMAX, p)) / PMAX;
  const Y = (gn) => H - B - (H - T - B) * Math.max(0, Math.min(GMAX, gn)) / GMAX;
  g.clearRect(0, 0, W, H);
  const fills = { medium: "rgba(240,165,0,0.22)", high: "rgba(46,160,67,0.30)" };
  for (const name of ["medium", "high"]) {
    const poly = reg.polygons[name];
    if (!poly) continue;
    g.beginPath();
    poly.forEach(([p, gn], i) => (i ? g.lineTo(X(p), Y(gn)) : g.moveTo(X(p), Y(gn))));
    g.closePath();
    g.fillStyle = fills[name];
    g.fill();
  }
  g.strokeStyle = COLORS.grid; g.lineWidth = 1;
  g.font = "10px system-ui, sans-serif"; g.fillStyle = COLORS.text;
  for (let p = 0; p <= PMAX; p += 20) {
    g.beginPath(); g.moveTo(X(p), T); g.lineTo(X(p), H - B); g.stroke();
    g.textAlign = "center"; g.textBaseline = "top"; g.fillText(`${p}`, X(p), H - B + 3);
  }
  for (let gn = 0; gn <= GMAX + 1e-9; gn += 0.2) {
    g.beginPath(); g.moveTo(L, Y(gn)); g.lineTo(W - R, Y(gn)); g.stroke();
    g.textAlign = "right"; g.textBaseline = "middle"; g.fillText(gn.toFixed(1), L - 4, Y(gn));
  }
  g.textAlign = "center"; g.textBaseline = "bottom";
  g.fillText("phase distortion at 1 rad/s [deg]", (L + W - R) / 2, H - 2);
  g.save(); g.translate(11, (T + H - B) / 2); g.rotate(-Math.PI / 2);
  g.textBaseline = "middle"; g.fillText("gain at 1 rad/s [-]", 0, 0); g.restore();
  g.textAlign = "left"; g.textBaseline = "top";
  g.fillText(`${reg.title}: high (green), medium (amber), low (rest)`, L + 4, T + 2);
  for (const a of AXES) {
    const sp = st[a], cp = cur[a];
    g.strokeStyle = AXIS_COLORS[a]; g.lineWidth = 1.3;
    g.beginPath(); g.arc(X(sp.phase_deg), Y(sp.gain), 5, 0, 2 * Math.PI); g.stroke();
    g.fillStyle = AXIS_COLORS[a];
    g.beginPath(); g.arc(X(cp.phase_deg), Y(cp.gain), 5, 0, 2 * Math.PI); g.fill();
  }
  // labels stacked at the right of each current point, one per axis
  const placed = [];
  for (const a of AXES) {
    const cp = cur[a];
    let y = Y(cp.gain) - 8;
    while (placed.some((q) => Math.abs(q - y) < 11)) y -= 11;
    placed.push(y);
    g.fillStyle = AXIS_COLORS[a]; g.textBaseline = "middle"; g.textAlign = "left";
    g.fillText(`${a} (${cp.region})`, X(cp.phase_deg) + 7, y);
  }
  const tilt = ["tilt_pitch", "tilt_roll"].map((k) =>
    `${k.replace("_", " ")}: gain ${cur[k].gain.toFixed(3)}, phase ${cur[k].phase_deg.toFixed(1)}°`);
  $("tilt-points").textContent = `${tilt.join("; ")} (low-pass, no published region)`;
}

// ----- hexapod -----------------------------------------------------------------------------
function rot321(phi, theta, psi) {     // body -> inertial, 3-2-1 Euler angles [rad]
  const [cf, sf, ct, st, cp, sp] = [Math.cos(phi), Math.sin(phi), Math.cos(theta),
    Math.sin(theta), Math.cos(psi), Math.sin(psi)];
  return [[ct * cp, sf * st * cp - cf * sp, cf * st * cp + sf * sp],
    [ct * sp, sf * st * sp + cf * cp, cf * st * sp - sf * cp],
    [-st, sf * ct, cf * ct]];
}
const mv = (M, v) => M.map((r) => r[0] * v[0] + r[1] * v[1] + r[2] * v[2]);

function setupTime() {
  const n = S.last.view.t.length, sl = $("time");
  if (+sl.max !== n - 1) { sl.max = String(n - 1); S.timeIndex = Math.min(S.timeIndex, n - 1); }
  sl.value = String(S.timeIndex);
}

function drawHexapod() {
  const c = $("hexapod"), g = c.getContext("2d"), W = c.width, H = c.height;
  const v = S.last.view, k = S.timeIndex, P = S.info.platform;
  const pos = ["surge", "sway", "heave"].map((d) => v.pose[d][k]);
  const deg = ["roll", "pitch", "yaw"].map((d) => v.pose[d][k]);
  const M = rot321(...deg.map((x) => x * Math.PI / 180));
  const base = P.base_joints_m, top = P.top_joints_m.map((p) => mv(M, p).map((x, i) => x + pos[i]));
  const head = mv(M, P.r_z_m).map((x, i) => x + pos[i]);
  // view: NED to screen (x right, y up), rotated by azimuth and elevation
  const { az, el: elev } = S.view;
  const rot = (p) => {                 // NED -> view: x right, y up
    const e = p[1], n = p[0], u = -p[2];          // east, north, up
    const x1 = Math.cos(az) * e - Math.sin(az) * n;
    const d1 = Math.sin(az) * e + Math.cos(az) * n;  // depth before tilting
    return [x1, Math.cos(elev) * u - Math.sin(elev) * d1];
  };
  // fit the neutral platform, the head and a margin for the motion into the canvas
  const fit = base.concat(P.top_joints_m, [P.r_z_m]).map(rot);
  const xs = fit.map((q) => q[0]), ys = fit.map((q) => q[1]);
  const [x0, x1] = [Math.min(...xs) - 0.4, Math.max(...xs) + 0.4];
  const [y0, y1] = [Math.min(...ys) - 0.3, Math.max(...ys) + 0.3];
  const scale = Math.min(W / (x1 - x0), (H - 50) / (y1 - y0));
  const cx = W / 2 - scale * (x0 + x1) / 2, cy = 30 + (H - 50) / 2 + scale * (y0 + y1) / 2;
  const proj = (p) => { const [x, y] = rot(p); return [cx + scale * x, cy - scale * y]; };
  g.clearRect(0, 0, W, H);
  const poly = (pts, stroke, fill) => {
    g.beginPath();
    pts.map(proj).forEach(([x, y], i) => (i ? g.lineTo(x, y) : g.moveTo(x, y)));
    g.closePath();
    if (fill) { g.fillStyle = fill; g.fill(); }
    g.strokeStyle = stroke; g.lineWidth = 1.5; g.stroke();
  };
  const ring = (pts) => { // joints in angular order around their centre
    const cx = pts.reduce((s, p) => s + p[0], 0) / 6, cy = pts.reduce((s, p) => s + p[1], 0) / 6;
    return pts.map((p, i) => [Math.atan2(p[1] - cy, p[0] - cx), i]).sort((a, b) => a[0] - b[0])
      .map(([, i]) => i);
  };
  const bo = ring(base), to = ring(P.top_joints_m);
  poly(bo.map((i) => base[i]), "#6b7687", "rgba(140,150,165,0.25)");
  for (let i = 0; i < 6; i++) {
    const u = Math.abs(v.stroke_use_percent[i][k]);
    const [x0, y0] = proj(base[i]), [x1, y1] = proj(top[i]);
    g.strokeStyle = useColor(u); g.lineWidth = 4;
    g.beginPath(); g.moveTo(x0, y0); g.lineTo(x1, y1); g.stroke();
  }
  poly(to.map((i) => top[i]), "#1f2d3d", "rgba(31,78,156,0.25)");
  // cab axes at the RC: x forward (red), y right (green), z down (blue), 0.5 m
  const rc = pos;
  for (const [j, col] of [[0, "#c62828"], [1, "#2e7d32"], [2, "#1565c0"]]) {
    const e = [0, 0, 0]; e[j] = 0.5;
    const tip = mv(M, e).map((x, i) => x + rc[i]);
    const [a0, b0] = proj(rc), [a1, b1] = proj(tip);
    g.strokeStyle = col; g.lineWidth = 2;
    g.beginPath(); g.moveTo(a0, b0); g.lineTo(a1, b1); g.stroke();
  }
  const [hx, hy] = proj(head);
  g.fillStyle = "#d9730d"; g.beginPath(); g.arc(hx, hy, 5, 0, 2 * Math.PI); g.fill();
  g.fillStyle = COLORS.text; g.font = "11px system-ui, sans-serif"; g.textAlign = "left";
  g.textBaseline = "top";
  const maxUse = Math.max(...v.stroke_use_percent.map((s) => Math.abs(s[k])));
  g.fillText(`surge ${(pos[0] * 100).toFixed(1)} cm  sway ${(pos[1] * 100).toFixed(1)} cm  ` +
    `heave ${(pos[2] * 100).toFixed(1)} cm (down +)`, 6, 6);
  g.fillText(`roll ${deg[0].toFixed(2)}°  pitch ${deg[1].toFixed(2)}°  yaw ${deg[2].toFixed(2)}°` +
    `   max stroke use ${maxUse.toFixed(0)} %`, 6, 21);
  g.fillText("drag to turn the view; ● pilot's head", 6, H - 16);
  $("time-label").textContent = `t = ${v.t[k].toFixed(2)} s of ${v.t[v.t.length - 1].toFixed(1)} s` +
    (v.beyond[k] ? " (beyond a limit)" : "");
}

function play() {                 // real time along the record; plots' marker at 10 Hz
  S.playing = !S.playing;
  $("play").textContent = S.playing ? "❚❚" : "▶";
  if (!S.playing || !S.last) return;
  const t = () => S.last.view.t;
  if (S.timeIndex >= t().length - 1) S.timeIndex = 0;
  let playT = t()[S.timeIndex], prev = performance.now(), lastPlots = 0;
  const step = (now) => {
    if (!S.playing) return;
    const ts = t();
    playT += (now - prev) / 1000;
    prev = now;
    let i = Math.min(S.timeIndex, ts.length - 1);
    while (i < ts.length - 1 && ts[i + 1] <= playT) i++;
    if (i !== S.timeIndex) {
      S.timeIndex = i;
      $("time").value = String(i);
      drawHexapod();
      if (now - lastPlots > 100) { lastPlots = now; for (const p of S.plots) p.redraw(false); }
    }
    if (i >= ts.length - 1) {
      S.playing = false;
      $("play").textContent = "▶";
      for (const p of S.plots) p.redraw(false);
      return;
    }
    requestAnimationFrame(step);
  };
  requestAnimationFrame(step);
}

// ----- save, load, optimise ----------------------------------------------------------------
async function save() {
  try {
    const { toml } = await api("POST", "/api/mts/toml", { mts: S.mts });
    const url = URL.createObjectURL(new Blob([toml], { type: "application/toml" }));
    const a = el("a", { href: url, download: `${S.mts.name || "mts"}.toml` });
    document.body.append(a);
    a.click();
    a.remove();
    setTimeout(() => URL.revokeObjectURL(url), 1000);
    status(`saved ${S.mts.name}.toml`);
  } catch (err) { status(err.message, true); }
}

async function load(file) {
  try {
    const { mts } = await api("POST", "/api/mts/parse", { toml: await file.text(), name: file.name });
    setMts(mts);
    status(`loaded ${file.name}`);
  } catch (err) { status(err.message, true); }
}

async function optimiseStart() {
  try {
    const body = { mts: S.mts, budget: parseInt($("opt-budget").value, 10),
      method: $("opt-method").value, free: $("opt-free").value,
      margin: (parseFloat($("opt-margin").value) || 0) / 100, robust: $("opt-robust").value };
    showOpt(await api("POST", "/api/optimise", body));
    $("opt-run").disabled = true; $("opt-cancel").disabled = false;
    S.optTimer = setInterval(pollOpt, 300);
  } catch (err) { $("opt-status").textContent = err.message; }
}

async function pollOpt() {
  try {
    const st = await api("GET", "/api/optimise");
    showOpt(st);
    if (st.state === "running") return;
    clearInterval(S.optTimer);
    $("opt-run").disabled = false; $("opt-cancel").disabled = true;
    if (st.state === "done" && st.result) setMts(st.result);
  } catch (err) { $("opt-status").textContent = err.message; }
}

function showOpt(st) {
  const p = $("opt-progress");
  p.max = st.total || 1;
  p.value = st.state === "done" ? p.max : (st.evaluations || 0);  // the polish may stop early
  const best = st.best_score === null || st.best_score === undefined ? "none yet"
    : st.feasible ? `${st.robust === "max" ? "worst" : "mean"} VMPE ` +
      `${st.best_score.toFixed(2)} % (within limits)`
      : "no MTS within limits yet";
  const msg = { running: `running: ${st.evaluations} of ${st.total} evaluations, best ${best}`,
    done: `done in ${st.seconds?.toFixed(1)} s: ${st.evaluations} evaluations, best ${best}; ` +
      "loaded into the controls (Undo goes back)",
    cancelled: "cancelled", failed: `failed: ${st.error}`, idle: "" }[st.state];
  $("opt-status").textContent = msg ?? "";
}

// ----- start -------------------------------------------------------------------------------
async function main() {
  try {
    S.info = await api("GET", "/api/session");
  } catch (err) { status(err.message, true); return; }
  const defaults = {};
  for (const t of S.info.tuned) defaults[t.name] = { min: t.default_min, max: t.default_max };
  S.info.default_bounds = defaults;
  S.mts = structuredClone(S.info.start);
  S.committed = JSON.stringify(S.mts);
  $("where").textContent = `${S.info.records.map((r) => r.name).join(", ")} on ` +
    `${S.info.platform.name}; start ${isFamily() ? S.info.family + " drive" : "MTS"} ` +
    `${S.info.start.name}`;
  const sel = $("record-select");
  S.info.records.forEach((r, i) => sel.append(el("option", { value: String(i),
    text: `${r.name} (${r.duration_s.toFixed(0)} s, ${r.rate_hz.toFixed(0)} Hz)`,
    title: r.pilot_offset || "" })));
  sel.addEventListener("change", () => { S.record = +sel.value; requestAssess(); });
  for (const m of S.info.optimise_methods) $("opt-method").append(el("option", { value: m, text: m }));
  if (isFamily()) {   // CMA-ES and a compass search over the family's parameters
    $("opt-budget").value = "300";
    $("opt-method").disabled = true; $("opt-free").disabled = true;
  }
  buildControls();
  refreshControls();
  $("mts-name").addEventListener("change", () => { S.mts.name = $("mts-name").value; commit(); });
  $("undo").addEventListener("click", undo);
  $("redo").addEventListener("click", redo);
  $("reset").addEventListener("click", () => setMts(structuredClone(S.info.start)));
  $("save").addEventListener("click", save);
  $("load").addEventListener("change", (e) => { if (e.target.files[0]) load(e.target.files[0]); e.target.value = ""; });
  $("opt-run").addEventListener("click", optimiseStart);
  $("opt-cancel").addEventListener("click", () => api("POST", "/api/optimise/cancel").then(showOpt));
  $("time").addEventListener("input", () => setTime(+$("time").value));
  $("play").addEventListener("click", play);
  document.addEventListener("keydown", (e) => {
    if (!(e.ctrlKey || e.metaKey) || e.target.matches("input[type=text], input[type=number]")) return;
    if (e.key === "z" && !e.shiftKey) { e.preventDefault(); undo(); }
    else if (e.key === "y" || (e.key === "z" && e.shiftKey)) { e.preventDefault(); redo(); }
  });
  const hc = $("hexapod");
  let drag = null;
  hc.addEventListener("pointerdown", (e) => { drag = [e.clientX, e.clientY]; hc.setPointerCapture(e.pointerId); });
  hc.addEventListener("pointerup", () => { drag = null; });
  hc.addEventListener("pointermove", (e) => {
    if (!drag || !S.last) return;
    S.view.az += (e.clientX - drag[0]) * 0.01;
    S.view.el = Math.max(-0.2, Math.min(1.4, S.view.el + (e.clientY - drag[1]) * 0.01));
    drag = [e.clientX, e.clientY];
    drawHexapod();
  });
  let resizeTimer = null;
  window.addEventListener("resize", () => {
    clearTimeout(resizeTimer);
    resizeTimer = setTimeout(() => { if (S.last) { S.plotRecord = -1; renderPlots(); } }, 200);
  });
  const poll = await api("GET", "/api/optimise");
  if (poll.state === "running") { showOpt(poll); $("opt-run").disabled = true; S.optTimer = setInterval(pollOpt, 300); }
  requestAssess();
}

main();
