// Dashboard of `tuner serve`: jobs, live convergence curves (uPlot, log y), a submit form and
// cancel buttons. Talks to the JSON API only; live progress through the job's SSE stream, read
// with fetch() so that the Authorization header can be sent.
"use strict";

const state = {
  cards: new Map(),   // id -> {el, chart, xs, ys, streaming, loaded, status}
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
  card = { el, chart: makeChart($(".chart", el)), xs: [], ys: [], streaming: false, loaded: false, status: null };
  state.cards.set(job.id, card);
  return card;
}

function addPoint(card, evaluations, cost) {
  card.xs.push(evaluations);
  card.ys.push(Math.max(cost, 1e-300));
  card.chart.setData([card.xs, card.ys]);
  card.el.dataset.points = String(card.xs.length);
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
  const p = job.progress;
  $(".meta", card.el).textContent =
    `iteration ${p.iteration} · evaluations ${p.evaluations}${p.max_evals ? "/" + p.max_evals : ""} · best cost ${fmtCost(p.best_cost)}` +
    (job.error ? ` · ${job.error}` : "");
  $(".gains", card.el).textContent = p.best_gains.length
    ? p.best_gains.map((g, i) => `${p.gain_names[i] || "x" + (i + 1)}=${Number(g).toPrecision(6)}`).join("  ")
    : "";
  $(".cancel-btn", card.el).style.display = job.status === "queued" || job.status === "running" ? "" : "none";
  if (!card.streaming && !card.loaded) {
    if (job.status === "queued" || job.status === "running") stream(job.id, card);
    else loadHistory(job.id, card);
  }
}

async function loadHistory(id, card) {
  card.loaded = true;
  try {
    const h = await api(`/v1/jobs/${id}/history?format=json`);
    const ie = h.columns.indexOf("evaluations"), ic = h.columns.indexOf("best_cost");
    card.xs = []; card.ys = [];
    for (const row of h.rows) addPoint(card, row[ie], row[ic]);
  } catch (e) { /* shown on the next refresh */ }
}

// Reads the job's event stream: one "progress" event per iteration, then "end".
async function stream(id, card) {
  card.streaming = true;
  card.xs = []; card.ys = [];
  try {
    const res = await fetch(`/v1/jobs/${id}/events`, { headers: headers({ Accept: "text/event-stream" }) });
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
        if (event === "progress") {
          const row = JSON.parse(data);
          addPoint(card, row.evaluations, row.best_cost);
        }
      }
    }
  } catch (e) {
    card.streaming = false;
    return;
  }
  card.streaming = false;
  card.loaded = true;
  refresh();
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
    const { jobs } = await api(`/v1/jobs?limit=${MAX_CARDS}`);
    $("#no-jobs").style.display = jobs.length ? "none" : "";
    for (const job of jobs) updateCard(job);
  } catch (e) {
    const el = $("#health");
    el.textContent = e.status === 401 ? "the server needs a token" : "unreachable: " + e.message;
    el.className = "health down";
  }
}

async function loadChoices() {
  const [{ algos }, { scenarios }] = await Promise.all([api("/v1/algos"), api("/v1/scenarios")]);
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
