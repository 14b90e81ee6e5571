// Dashboard of `tuner serve`: jobs, live convergence curves (uPlot, log scales, the scenario's
// cost named on the y axis), a finished job's best gains (their response on the job's scenario
// and key metrics, from GET /v1/jobs/ID/response), a compare chart of the ticked jobs' curves, a
// submit form with the job's fields (bounds, swarm, iterations, target) and cancel buttons. Talks to the JSON API only. Live progress of every job comes through ONE
// event stream (/v1/events, read with fetch() so that the Authorization header can be sent):
// a browser opens at most six connections to a server, and one stream per job froze the page at
// six live jobs. The job list (summaries, one request at a time) is polled every second.
"use strict";

const state = {
  cards: new Map(),    // id -> {el, chart, loaded, status, ylabel, response}
  series: new Map(),   // id -> {xs, ys, complete}: the curve, from the stream or the history
  algosLoaded: false,
  scenarioCost: new Map(),  // shipped scenario -> its cost in words (GET /v1/scenarios)
  controllers: [],          // GET /v1/controllers: gain names and default boxes
  compare: new Set(),       // ids ticked for the compare chart
  compareChart: null, compareKey: "",
};
const PALETTE = ["#1f77b4", "#ff7f0e", "#2ca02c", "#d62728", "#9467bd", "#8c564b", "#e377c2", "#7f7f7f", "#bcbd22", "#17becf"];
const DASHES = [[], [8, 4], [2, 3], [8, 3, 2, 3]];
const MAX_CARDS = 24;

const $ = (sel, root = document) => root.querySelector(sel);
const tokenInput = $("#token");
tokenInput.value = localStorage.getItem("tuner-token") || "";
tokenInput.addEventListener("change", () => { localStorage.setItem("tuner-token", tokenInput.value); refresh(); });

function headers(extra = {}) {
  const h = { ...extra };
  if (tokenInput.value) h["Authorization"] = "Bearer " + tokenInput.value;
  return h;
}

async function api(path, options = {}) {
  const res = await fetch(path, { ...options, headers: headers(options.headers || {}) });
  const text = await res.text();
  let body = null;
  try { body = text ? JSON.parse(text) : null; } catch (e) { body = { error: text }; }
  if (!res.ok) {
    const err = new Error((body && body.error) || ("HTTP " + res.status));
    err.status = res.status;
    err.field = body && body.field;
    throw err;
  }
  return body;
}

function fmtCost(c) { return c === null || c === undefined ? "–" : Number(c).toPrecision(6); }

// The width a chart in `container` may take (its box, less the card's padding).
function widthOf(container, fallback = 600) {
  const w = container.clientWidth;
  return Math.max(240, (w || fallback) - 4);
}

// The x range of a curve of best cost against evaluations: from the data's start to the job's
// evaluation budget (a live curve grows towards the right edge; an early stop or a cancel shows
// as a curve that ends short of it), or to the data's end when the budget is unknown.
function budgetRange(budget) {
  return (u, lo, hi) => {
    const end = Math.max(hi || 1, budget || 0, 1);
    const start = lo === null || lo === undefined ? 1 : Math.min(lo, end);
    return start < end ? [start, end] : [start / 2, end * 2];
  };
}

// The x axis's ticks on its log scale: 1, 10, 100, ... (and 2 and 5 times those when a decade is
// wide enough for them), then the axis's end, the job's budget, labelled too unless a tick is
// already within 48 px of it (6000 is read at the right edge, not guessed between 1000 and
// 10000). Written on `el` as data-xticks (the tests read it).
function budgetSplits(el) {
  return (u, axisIdx, min, max) => {
    const decades = Math.log10(max) - Math.log10(min);
    const plotWidth = Math.max(1, u.width - 80);  // less the y axis and its label
    const perDecade = decades > 0 ? plotWidth / decades : plotWidth;
    const mults = perDecade >= 240 ? [1, 2, 5] : perDecade >= 120 ? [1, 3] : [1];
    const ticks = [];
    for (let d = Math.floor(Math.log10(min)); d <= Math.ceil(Math.log10(max)); d++)
      for (const m of mults) {
        const v = m * 10 ** d;
        if (v >= min * (1 - 1e-9) && v <= max * (1 + 1e-9)) ticks.push(v);
      }
    const px = (v) => (decades > 0 ? (Math.log10(v) - Math.log10(min)) / decades : 0) * plotWidth;
    if (ticks.length && px(max) - px(ticks[ticks.length - 1]) < 48) ticks.pop();
    ticks.push(max);
    el.dataset.xticks = ticks.join(",");
    return ticks;
  };
}

// The x axis: evaluations on a log scale, labelled up to the budget at its end. Every tick draws
// its grid line; the labels are the powers of ten and the end (uPlot's own log filter would drop
// the end's label).
function evaluationsAxis(el) {
  const labelled = (v, i, all) => i === all.length - 1 || Math.abs(Math.log10(v) - Math.round(Math.log10(v))) < 1e-9;
  return {
    label: "evaluations", size: 40, splits: budgetSplits(el),
    filter: (u, splits) => splits.map((v, i) => (labelled(v, i, splits) ? v : null)),
  };
}

// uPlot hooks that write the x axis's end, as drawn, on `el` (data-xmax: the tests read it).
function xmaxHook(el) {
  return { setScale: [(u, key) => { if (key === "x") el.dataset.xmax = String(u.scales.x.max); }] };
}

// The y axis's label as drawn: `text` when it fits along a plot `height` px tall (uPlot's label
// font), else "best cost" (a long cost, "best cost: mean over 8 plant variants of (...)", would be
// cut at both ends). `el` keeps the full text as data-ylabel (and as its tooltip), the drawn one
// as data-yaxis.
const AXIS_LABEL_FONT = "bold 12px system-ui, -apple-system, sans-serif";
function fittedLabel(el, text, height) {
  const ctx = document.createElement("canvas").getContext("2d");
  ctx.font = AXIS_LABEL_FONT;
  const drawn = ctx.measureText(text).width <= height - 90 ? text : "best cost";
  el.dataset.ylabel = text;
  el.dataset.yaxis = drawn;
  el.title = drawn === text ? "" : text;
  return drawn;
}

function makeChart(container, ylabel, budget, card) {
  const opts = {
    width: widthOf(container), height: 220,
    scales: { x: { time: false, distr: 3, range: budgetRange(budget) }, y: { distr: 3 } },
    axes: [evaluationsAxis(card || container), { label: fittedLabel(container, ylabel, 220), labelFont: AXIS_LABEL_FONT, size: 70 }],
    series: [{ label: "evaluations" }, { label: ylabel, stroke: "#0b57a4", width: 2, points: { show: false } }],
    legend: { show: false },
    cursor: { drag: { x: false, y: false } },
    hooks: xmaxHook(card || container),
  };
  const chart = new uPlot(opts, [[], []], container);
  chart.ylabel = ylabel;
  chart.budget = budget;
  return chart;
}

// "best <cost>" for the y axis: the scenario's cost terms (a shipped scenario's from the
// catalogue, an inline one's once its response is loaded).
function costLabel(job, costName) {
  const r = job.request;
  const name = costName || (typeof r.scenario === "string" ? state.scenarioCost.get(r.scenario) : null);
  return name ? `best cost: ${name}` : "best cost (the inline scenario's)";
}

function cardFor(job) {
  let card = state.cards.get(job.id);
  if (card) return card;
  const el = document.createElement("div");
  el.className = "job";
  el.dataset.jobId = job.id;
  el.innerHTML = `
    <div class="job-head"><span class="title">#${job.id}</span>
      <span class="job-status"></span><span class="what sub"></span>
      <label class="compare-tick sub"><input type="checkbox" class="compare-box"> compare</label>
      <button class="cancel-btn" type="button">Cancel</button></div>
    <div class="chart"></div>
    <div class="meta"></div>
    <div class="gains"></div>
    <div class="result" hidden>
      <div class="response"><div class="response-title sub"></div><div class="response-chart"></div></div>
      <div class="numbers"><table class="metrics"></table><div class="notes"></div></div>
    </div>`;
  $(".compare-box", el).addEventListener("change", (ev) => {
    if (ev.target.checked) state.compare.add(job.id); else state.compare.delete(job.id);
    drawCompare();
  });
  $(".cancel-btn", el).addEventListener("click", async (ev) => {
    ev.target.disabled = true;
    try {
      // POSTs are JSON (the server refuses other types: no cross-site form can cancel a job).
      await api(`/v1/jobs/${job.id}/cancel`, { method: "POST", headers: { "Content-Type": "application/json" }, body: "{}" });
    } catch (e) { $(".meta", el).textContent = e.message; }
    refresh();
  });
  const jobs = $("#jobs");
  // Newest first.
  const after = [...jobs.children].find((c) => Number(c.dataset.jobId) < job.id);
  jobs.insertBefore(el, after || null);
  card = { el, chart: makeChart($(".chart", el), costLabel(job), job.progress.max_evals, el), loaded: false, status: null, response: null };
  state.cards.set(job.id, card);
  draw(job.id);
  return card;
}

// The progress line and the best gains: from the list, or from the stream's last row when that
// is newer (the stream is live, the list a second behind).
function renderProgress(card) {
  const job = card.job;
  if (!job) return;
  const p = { ...job.progress };
  const row = card.row;
  if (row && row.evaluations > p.evaluations && (job.status === "queued" || job.status === "running")) {
    p.iteration = row.iteration; p.evaluations = row.evaluations;
    p.best_cost = row.best_cost; p.best_gains = row.best_gains;
  }
  $(".meta", card.el).textContent =
    `iteration ${p.iteration} · evaluations ${p.evaluations}${p.max_evals ? "/" + p.max_evals : ""} · best cost ${fmtCost(p.best_cost)}` +
    (job.error ? ` · ${job.error}` : "");
  $(".gains", card.el).textContent = p.best_gains.length
    ? p.best_gains.map((g, i) => `${p.gain_names[i] || "x" + (i + 1)}=${Number(g).toPrecision(6)}`).join("  ")
    : "";
}

function seriesFor(id) {
  let s = state.series.get(id);
  if (!s) { s = { xs: [], ys: [], complete: false }; state.series.set(id, s); }
  return s;
}

// Redraws a job's curve from its series (if the job has a card yet).
function draw(id) {
  const card = state.cards.get(id), s = state.series.get(id);
  if (!card || !s) return;
  card.chart.setData([s.xs, s.ys]);
  card.el.dataset.points = String(s.xs.length);
  if (state.compare.has(id)) drawCompare();
}

function updateCard(job) {
  const card = cardFor(job);
  card.status = job.status;
  const st = $(".job-status", card.el);
  st.textContent = job.status;
  st.className = "job-status " + job.status;
  card.el.dataset.status = job.status;
  const r = job.request;
  $(".what", card.el).textContent = `${r.controller} · ${typeof r.scenario === "string" ? r.scenario : "inline " + (r.scenario.name || "")} · ${job.algorithm} · seed ${r.seed}`;
  card.job = job;
  renderProgress(card);
  const live = job.status === "queued" || job.status === "running";
  $(".cancel-btn", card.el).style.display = live ? "" : "none";
  // A live job's curve comes from the stream; an ended one's from its history, once (unless the
  // stream saw it to its end).
  const s = state.series.get(job.id);
  if (!live && !card.loaded && !(s && s.complete)) loadHistory(job.id, card);
  if (!live && !card.response && job.progress.best_gains.length) loadResponse(job.id, card);
}

const METRICS = [
  ["settling_time", "settling time", "s", 4], ["overshoot_pct", "overshoot", "%", 4],
  ["steady_state_error_deg", "steady-state error", "°", 3], ["rmse", "RMSE", "rad", 4],
  ["itae", "ITAE", "", 5], ["chattering", "chattering ΣΔu", "V", 4], ["peak_u", "peak u", "V", 4],
];

// A finished job's best gains: their response on the job's scenario (nominal plant) and metrics.
async function loadResponse(id, card) {
  card.response = "loading";
  let r;
  try {
    r = await api(`/v1/jobs/${id}/response`);
  } catch (e) { card.response = null; return; /* tried again on the next refresh */ }
  card.response = r;
  const box = $(".result", card.el);
  box.hidden = false;
  const deg = (v) => (v === null ? null : v * 180 / Math.PI);
  $(".response-title", card.el).textContent =
    `best gains on ${r.scenario} (nominal plant)` + (r.diverged ? ": diverged" : "");
  const holder = $(".response-chart", card.el);
  holder.innerHTML = "";
  card.responseChart = new uPlot({
    width: widthOf(holder, 560), height: 200,
    scales: { x: { time: false } },
    axes: [{ label: "time (s)", size: 40 }, { label: "θ (deg)", size: 60 }],
    series: [{ label: "t" },
      { label: "θ", stroke: "#0b57a4", width: 2, points: { show: false } },
      { label: "θd", stroke: "#d62728", width: 1.5, dash: [6, 4], points: { show: false } }],
    legend: { show: true, live: false },
    cursor: { drag: { x: false, y: false } },
  }, [r.t, r.theta.map(deg), r.theta_d.map(deg)], holder);
  const m = r.metrics || {};
  const num = (v, digits) => (v === null || v === undefined ? "–" : Number(v).toPrecision(digits));
  $(".metrics", card.el).innerHTML =
    `<tr><th>cost</th><td>${num(r.cost, 6)}</td><td class="sub">${r.cost_name}</td></tr>` +
    METRICS.map(([k, label, unit, d]) => `<tr data-metric="${k}"><th>${label}</th><td>${num(m[k], d)}</td><td class="sub">${unit}</td></tr>`).join("");
  card.el.dataset.response = String(r.t.length);
  showNotes(id, card);
  // An inline scenario's cost is named now: its curve's axis says so.
  const label = costLabel(card.job, r.cost_name);
  if (label !== card.chart.ylabel) {
    card.chart.destroy();
    card.chart = makeChart($(".chart", card.el), label, card.chart.budget, card.el);
    draw(id);
  }
}

// Under a finished job's metrics, what tuner prints after them: the gains the box stopped, and
// the sensitivity check's verdict (FRAGILE, or a cost found in a narrow dip, in red), from the
// job's result (GET /v1/jobs/ID; an interrupted or cancelled job has no sensitivity check).
async function showNotes(id, card) {
  let job;
  try { job = await api(`/v1/jobs/${id}`); } catch (e) { return; }
  const res = job.result || {};
  const notes = $(".notes", card.el);
  notes.innerHTML = "";
  const add = (text, warn, kind) => {
    const p = document.createElement("p");
    p.textContent = text;
    p.dataset.note = kind;
    if (warn) p.className = "warn";
    notes.appendChild(p);
  };
  if (Array.isArray(res.at_bound) && res.at_bound.length)
    add(`at bound: ${res.at_bound.join(", ")}: the box stopped the search there; a wider box may do better`, false, "at_bound");
  const s = res.sensitivity;
  if (s && s.verdict) add(`verdict: ${s.verdict}`, s.fragile || s.narrow_dip, "verdict");
}

// Every ticked job's best cost against evaluations on one chart; each curve is a step function,
// so it is carried forward to the evaluations where only the others have a row, up to its last.
function drawCompare() {
  const ids = [...state.compare].filter((id) => state.series.has(id)).sort((a, b) => a - b);
  const holder = $("#compare-chart");
  holder.dataset.series = String(ids.length);
  $("#compare-hint").style.display = ids.length >= 2 ? "none" : "";
  const key = ids.join(",");
  if (ids.length < 2) {
    if (state.compareChart) { state.compareChart.destroy(); state.compareChart = null; state.compareKey = ""; }
    holder.dataset.points = "0";
    return;
  }
  const xs = [...new Set(ids.flatMap((id) => state.series.get(id).xs))].sort((a, b) => a - b);
  const data = [xs];
  for (const id of ids) {
    const s = state.series.get(id);
    const ys = new Array(xs.length).fill(null);
    let j = -1;
    for (let i = 0; i < xs.length; i++) {
      while (j + 1 < s.xs.length && s.xs[j + 1] <= xs[i]) j++;
      // Carried forward to its own last row, not beyond: a job that ended sooner (a smaller
      // budget, a target, a cancel) shows a curve that ends where it ended.
      ys[i] = j >= 0 && xs[i] <= s.xs[s.xs.length - 1] ? s.ys[j] : null;
    }
    data.push(ys);
  }
  if (key !== state.compareKey) {
    if (state.compareChart) state.compareChart.destroy();
    const series = [{ label: "evaluations" }];
    ids.forEach((id, k) => {
      const card = state.cards.get(id), job = card && card.job;
      const what = job ? `${job.request.controller} · ${job.algorithm} · seed ${job.request.seed}` : "";
      series.push({ label: `#${id} ${what}`, stroke: PALETTE[k % 10], dash: DASHES[Math.floor(k / 10) % 4], width: 2, points: { show: false } });
    });
    const names = new Set(ids.map((id) => { const c = state.cards.get(id); return c ? costLabel(c.job) : ""; }));
    const budget = Math.max(0, ...ids.map((id) => { const c = state.cards.get(id); return (c && c.chart.budget) || 0; }));
    state.compareChart = new uPlot({
      width: widthOf(holder, 1000), height: 300,
      scales: { x: { time: false, distr: 3, range: budgetRange(budget) }, y: { distr: 3 } },
      axes: [evaluationsAxis(holder), { label: fittedLabel(holder, names.size === 1 ? [...names][0] : "best cost (different costs!)", 300), labelFont: AXIS_LABEL_FONT, size: 70 }],
      series, legend: { show: true, live: false },
      cursor: { drag: { x: false, y: false } },
      hooks: xmaxHook(holder),
    }, data, holder);
    state.compareKey = key;
  } else {
    state.compareChart.setData(data);
  }
  holder.dataset.points = String(xs.length);
}

// Charts follow the page's width.
let resizeTimer = null;
window.addEventListener("resize", () => {
  clearTimeout(resizeTimer);
  resizeTimer = setTimeout(() => {
    for (const card of state.cards.values()) {
      card.chart.setSize({ width: widthOf($(".chart", card.el)), height: 220 });
      if (card.responseChart) card.responseChart.setSize({ width: widthOf($(".response-chart", card.el), 560), height: 200 });
    }
    if (state.compareChart) state.compareChart.setSize({ width: widthOf($("#compare-chart"), 1000), height: 300 });
  }, 100);
});

async function loadHistory(id, card) {
  card.loaded = true;
  try {
    const h = await api(`/v1/jobs/${id}/history?format=json`);
    const ie = h.columns.indexOf("evaluations"), ic = h.columns.indexOf("best_cost");
    const s = { xs: [], ys: [], complete: true };
    for (const row of h.rows) { s.xs.push(row[ie]); s.ys.push(Math.max(row[ic], 1e-300)); }
    state.series.set(id, s);
    draw(id);
  } catch (e) { card.loaded = false; /* tried again on the next refresh */ }
}

function onEvent(event, data) {
  const d = JSON.parse(data);
  if (event === "progress") {
    const s = seriesFor(d.job);
    if (d.index === 0) { s.xs = []; s.ys = []; s.complete = false; }  // a (re)connected stream
    if (d.index !== s.xs.length) return;  // a row seen already
    s.xs.push(d.evaluations);
    s.ys.push(Math.max(d.best_cost, 1e-300));
    draw(d.job);
    const card = state.cards.get(d.job);
    if (card) { card.row = d; renderProgress(card); }
  } else if (event === "end") {
    seriesFor(d.job).complete = true;
    refresh();  // the card's final status and result
  } else if (event === "status") {
    refresh();
  }
}

// The one event stream for all jobs; reopened a second after it ends or fails.
async function streamAll() {
  try {
    const res = await fetch("/v1/events", { headers: headers({ Accept: "text/event-stream" }) });
    if (!res.ok) throw new Error("HTTP " + res.status);
    const reader = res.body.getReader();
    const decoder = new TextDecoder();
    let buf = "";
    for (;;) {
      const { value, done } = await reader.read();
      if (done) break;
      buf += decoder.decode(value, { stream: true });
      let cut;
      while ((cut = buf.indexOf("\n\n")) >= 0) {
        const block = buf.slice(0, cut);
        buf = buf.slice(cut + 2);
        let event = "message", data = "";
        for (const line of block.split("\n")) {
          if (line.startsWith("event: ")) event = line.slice(7);
          else if (line.startsWith("data: ")) data += line.slice(6);
        }
        if (data) onEvent(event, data);
      }
    }
  } catch (e) { /* the server is away: the health line says so */ }
  setTimeout(streamAll, 1000);
}

// One refresh at a time: a slow answer (a loaded server) never piles up list requests.
let refreshing = null;
function refresh() {
  if (!refreshing) refreshing = refreshOnce().finally(() => { refreshing = null; });
  return refreshing;
}

async function refreshOnce() {
  try {
    const h = await api("/v1/health");
    const el = $("#health");
    el.textContent = `up · ${h.running} running · ${h.queued} queued · ${h.workers} worker(s)`;
    el.className = "health";
    if (!state.algosLoaded) await loadChoices();
    const { jobs } = await api(`/v1/jobs?limit=${MAX_CARDS}`);  // summaries: no scenario bodies
    $("#no-jobs").style.display = jobs.length ? "none" : "";
    for (const job of jobs) updateCard(job);
  } catch (e) {
    const el = $("#health");
    el.textContent = e.status === 401 ? "the server needs a token" : "unreachable: " + e.message;
    el.className = "health down";
  }
}

async function loadChoices() {
  const [{ algos }, { scenarios }, { controllers }] = await Promise.all([api("/v1/algos"), api("/v1/scenarios"), api("/v1/controllers")]);
  const ctl = $("#f-controller");
  const chosen = ctl.value || "stsmc";
  ctl.innerHTML = controllers.map((c) => `<option value="${c.name}"${c.name === chosen ? " selected" : ""} title="${c.description}">${c.name} (${c.gain_names.join(", ")})</option>`).join("");
  $("#algos").innerHTML = algos.map((a) => `<option value="${a.name}">${a.summary}</option>`).join("");
  const sel = $("#f-scenario");
  sel.innerHTML = scenarios.map((s) => `<option${s.name === "paper-nominal" ? " selected" : ""}>${s.name}</option>`).join("");
  for (const s of scenarios) if (s.cost) state.scenarioCost.set(s.name, s.cost);
  state.controllers = controllers;
  renderBounds();
  state.algosLoaded = true;
}

// One low/high pair per gain of the chosen controller, its default box as placeholders.
function renderBounds() {
  const c = state.controllers.find((x) => x.name === $("#f-controller").value);
  const fs = $("#f-bounds");
  const legend = $("legend", fs).outerHTML;
  if (!c) { fs.innerHTML = legend; return; }
  fs.innerHTML = legend + c.gain_names.map((g, i) =>
    `<label class="bound">${g} <span><input type="number" step="any" id="f-bound-${g}-lo" data-gain="${g}" data-side="lo" placeholder="${c.lower[i]}">` +
    ` – <input type="number" step="any" id="f-bound-${g}-hi" data-gain="${g}" data-side="hi" placeholder="${c.upper[i]}"></span></label>`).join("");
}
$("#f-controller").addEventListener("change", renderBounds);

// The form's input for a field the server named ("max_evals", "bounds.c").
const FIELD_INPUTS = { controller: "#f-controller", scenario: "#f-scenario", algo: "#f-algo", seed: "#f-seed",
  max_evals: "#f-max-evals", time_limit: "#f-time-limit", target: "#f-target", swarm: "#f-swarm", iterations: "#f-iterations" };
function inputOfField(field) {
  if (!field) return null;
  if (field.startsWith("bounds.")) return $(`#f-bound-${field.slice(7).split(/[.\[]/)[0]}-lo`) || $("#f-bounds");
  if (field === "bounds") return $("#f-bounds");
  return FIELD_INPUTS[field] ? $(FIELD_INPUTS[field]) : null;
}

$("#submit-form").addEventListener("submit", async (ev) => {
  ev.preventDefault();
  const msg = $("#submit-message");
  const body = {
    controller: $("#f-controller").value,
    scenario: $("#f-scenario").value,
    algo: $("#f-algo").value,
    seed: Number($("#f-seed").value),
    max_evals: Number($("#f-max-evals").value),
  };
  const tl = $("#f-time-limit").value;
  if (tl !== "") body.time_limit = Number(tl);
  for (const [key, sel] of [["target", "#f-target"], ["swarm", "#f-swarm"], ["iterations", "#f-iterations"]]) {
    const v = $(sel).value;
    if (v !== "") body[key] = Number(v);
  }
  // A gain with either side filled is sent; the other side is the default box's.
  const bounds = {};
  for (const lo of document.querySelectorAll("#f-bounds input[data-side=lo]")) {
    const hi = $(`#f-bound-${lo.dataset.gain}-hi`);
    if (lo.value === "" && hi.value === "") continue;
    bounds[lo.dataset.gain] = [Number(lo.value === "" ? lo.placeholder : lo.value), Number(hi.value === "" ? hi.placeholder : hi.value)];
  }
  if (Object.keys(bounds).length) body.bounds = bounds;
  for (const el of document.querySelectorAll("#submit-form .invalid")) el.classList.remove("invalid");
  // The previous answer (an error, say) is not this submission's: say it is on its way.
  msg.textContent = "submitting…";
  msg.className = "message";
  try {
    const r = await api("/v1/jobs", { method: "POST", headers: { "Content-Type": "application/json" }, body: JSON.stringify(body) });
    msg.textContent = `job ${r.id} ${r.status}`;
    msg.className = "message";
  } catch (e) {
    msg.textContent = e.message;
    msg.className = "message error";
    const input = inputOfField(e.field);
    if (input) input.classList.add("invalid");
  }
  refresh();
});

// The next refresh is due a second after the previous one ended, not every second regardless.
(async function poll() {
  await refresh();
  setTimeout(poll, 1000);
})();
streamAll();
