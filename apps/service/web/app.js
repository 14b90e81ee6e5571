// Dashboard of `tuner serve`: jobs, live convergence curves (uPlot, log y), a submit form and
// cancel buttons. Talks to the JSON API only. Live progress of every job comes through ONE
// event stream (/v1/events, read with fetch() so that the Authorization header can be sent):
// a browser opens at most six connections to a server, and one stream per job froze the page at
// six live jobs. The job list (summaries, one request at a time) is polled every second.
"use strict";

const state = {
  cards: new Map(),    // id -> {el, chart, loaded, status}
  series: new Map(),   // id -> {xs, ys, complete}: the curve, from the stream or the history
  algosLoaded: false,
};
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

function makeChart(container) {
  const opts = {
    width: 420, height: 180,
    scales: { x: { time: false }, y: { distr: 3 } },
    axes: [{ label: "evaluations", size: 36 }, { label: "best cost", size: 64 }],
    series: [{ label: "evaluations" }, { label: "best cost", stroke: "#0b57a4", width: 2, points: { show: false } }],
    legend: { show: false },
    cursor: { drag: { x: false, y: false } },
  };
  return new uPlot(opts, [[], []], container);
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
      <button class="cancel-btn" type="button">Cancel</button></div>
    <div class="chart"></div>
    <div class="meta"></div>
    <div class="gains"></div>`;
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
  card = { el, chart: makeChart($(".chart", el)), loaded: false, status: null };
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
}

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
  state.algosLoaded = true;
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
  try {
    const r = await api("/v1/jobs", { method: "POST", headers: { "Content-Type": "application/json" }, body: JSON.stringify(body) });
    msg.textContent = `job ${r.id} ${r.status}`;
    msg.className = "message";
  } catch (e) {
    msg.textContent = e.message;
    msg.className = "message error";
  }
  refresh();
});

// The next refresh is due a second after the previous one ended, not every second regardless.
(async function poll() {
  await refresh();
  setTimeout(poll, 1000);
})();
streamAll();
