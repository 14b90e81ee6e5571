// The dashboard of `tuner serve`, end to end in headless Chromium (Debian's /usr/bin/chromium,
// driven by playwright-core): submit a job from the page and see its curve grow, cancel another
// with its button, a finished job's full-width curve with its cost named, its response and
// metrics, the form's swarm / iterations / target / bounds fields, the compare chart, then ten
// live jobs at once (the page keeps one event stream and at most one
// job-list request in flight, and every card's curve grows), keep screenshots. Loopback only;
// the server is always killed at the end.
//   node tests/serve/dashboard.test.mjs --tuner build/bin/tuner --artifacts build/test-artifacts
// Exit 0 pass, 1 fail, 77 skipped (no Chromium or no playwright-core: run scripts/setup.sh).
// playwright-core is pinned (package-lock.json) at 1.61.1, the last release that runs on Node 18:
// Debian 12 ships Node 18.20.4; from 1.62 the engines field asks for Node 20 (1.65.2 refused to
// start on 18).
import { spawn } from "node:child_process";
import { existsSync, mkdirSync, mkdtempSync, rmSync } from "node:fs";
import { createRequire } from "node:module";
import { tmpdir } from "node:os";
import { dirname, join, resolve } from "node:path";
import { fileURLToPath } from "node:url";

const here = dirname(fileURLToPath(import.meta.url));
const arg = (name, fallback) => {
  const i = process.argv.indexOf(name);
  return i > 0 ? process.argv[i + 1] : fallback;
};
const tuner = resolve(arg("--tuner", join(here, "../../build/bin/tuner")));
const artifacts = resolve(arg("--artifacts", join(here, "../../build/test-artifacts")));
const chromiumPath = "/usr/bin/chromium";

let playwright;
try {
  playwright = createRequire(join(here, "package.json"))("playwright-core");
} catch (e) {
  console.log("SKIP: playwright-core is not installed in tests/serve/node_modules (run scripts/setup.sh)");
  process.exit(77);
}
if (!existsSync(chromiumPath)) {
  console.log(`SKIP: ${chromiumPath} is missing (run scripts/setup.sh)`);
  process.exit(77);
}

const work = mkdtempSync(join(tmpdir(), "tuner-dashboard-"));
let server = null, context = null;
const watchdog = setTimeout(() => fail("timed out after 150 s"), 150_000);

function cleanup() {
  if (server && server.exitCode === null) server.kill("SIGKILL");
  rmSync(work, { recursive: true, force: true });
}
process.on("exit", cleanup);

async function fail(message) {
  console.error("FAIL: " + message);
  try { if (context) await context.close(); } catch (e) { /* already gone */ }
  process.exit(1);
}

function check(cond, message) {
  if (!cond) throw new Error(message);
  console.log("ok - " + message);
}

function startServer() {
  return new Promise((resolvePort, reject) => {
    server = spawn(tuner, ["serve", "--port", "0", "--db", join(work, "jobs.db"), "--workers", "10", "--log-level", "warn"],
      { stdio: ["ignore", "pipe", "pipe"] });
    let out = "", err = "";
    const timer = setTimeout(() => reject(new Error("tuner serve did not start: " + err)), 10_000);
    server.stdout.on("data", (d) => {
      out += d;
      const m = out.match(/listening on http:\/\/127\.0\.0\.1:(\d+)/);
      if (m) { clearTimeout(timer); resolvePort(Number(m[1])); }
    });
    server.stderr.on("data", (d) => { err += d; });
    server.on("exit", (code) => { clearTimeout(timer); reject(new Error(`tuner serve exited (${code}): ${err}`)); });
  });
}

const sleep = (ms) => new Promise((r) => setTimeout(r, ms));

async function waitFor(fn, what, timeoutMs = 60_000) {
  const end = Date.now() + timeoutMs;
  for (;;) {
    const v = await fn();
    if (v) return v;
    if (Date.now() > end) throw new Error("timed out waiting for " + what);
    await sleep(50);
  }
}

async function main() {
  const port = await startServer();
  const base = `http://127.0.0.1:${port}`;
  console.log(`server on ${base}`);
  const userDataDir = join(work, "chromium-profile");  // new and empty
  mkdirSync(userDataDir);
  context = await playwright.chromium.launchPersistentContext(userDataDir, {
    executablePath: chromiumPath,
    headless: true,
    args: ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
           "--disable-background-networking", "--disable-component-update", "--disable-sync"],
    viewport: { width: 1280, height: 900 },
  });
  const page = context.pages()[0] || (await context.newPage());
  const errors = [];
  page.on("pageerror", (e) => errors.push(e.message));
  // The page's requests in flight, by kind: event streams (one per job froze the page at the
  // browser's six connections per server) and job-list polls (never two at once).
  const inflight = { events: 0, list: 0 }, most = { events: 0, list: 0 };
  const kind = (url) => (/\/v1\/(jobs\/\d+\/)?events/.test(url) ? "events" : /\/v1\/jobs\?/.test(url) ? "list" : null);
  page.on("request", (r) => {
    const k = kind(r.url());
    if (k) most[k] = Math.max(most[k], ++inflight[k]);
  });
  const settled = (r) => { const k = kind(r.url()); if (k) inflight[k]--; };
  page.on("requestfinished", settled);
  page.on("requestfailed", settled);
  await page.goto(base + "/");
  await page.waitForFunction(() => document.querySelector("#health").textContent.startsWith("up"));
  check(await page.evaluate(() => typeof uPlot === "function"), "the page loads uPlot from the server");
  await page.waitForFunction(() => document.querySelectorAll("#f-scenario option").length >= 4);

  // Record every change of a card's point count, with its status then, inside the page.
  await page.evaluate(() => {
    window.__points = {};
    new MutationObserver((records) => {
      for (const r of records) {
        const el = r.target;
        if (!el.dataset || !el.dataset.jobId) continue;
        (window.__points[el.dataset.jobId] ||= []).push([el.dataset.status, Number(el.dataset.points || 0)]);
      }
    }).observe(document.querySelector("#jobs"), { subtree: true, attributes: true, attributeFilter: ["data-points"] });
  });

  // 1. Submit a job from the form and watch its curve grow while it runs.
  await page.selectOption("#f-controller", "stsmc");
  await page.selectOption("#f-scenario", "tracking");
  await page.fill("#f-algo", "pso");
  await page.fill("#f-seed", "3");
  await page.fill("#f-max-evals", "6000");
  await page.click("#f-submit");
  await page.waitForFunction(() => /job \d+ queued/.test(document.querySelector("#submit-message").textContent));
  const first = Number((await page.textContent("#submit-message")).match(/job (\d+)/)[1]);
  // 2. And a long one, to cancel (hardware-robust: no optimum on a corner of the box, so no run
  // of repeated points answered without simulating, docs/optimisation.md §9a).
  await page.selectOption("#f-scenario", "hardware-robust");
  await page.fill("#f-max-evals", "90000");
  await page.click("#f-submit");
  await page.waitForFunction((n) => new RegExp(`job ${n + 1} queued`).test(document.querySelector("#submit-message").textContent), first);
  const second = first + 1;

  const card = (id) => `.job[data-job-id="${id}"]`;
  await waitFor(async () => (await page.evaluate((sel) => {
    const el = document.querySelector(sel);
    return el && el.dataset.status === "done" && el.dataset.points === "200";
  }, card(first))), `job ${first} to finish with 200 points (one per PSO iteration)`);
  const seen = [...new Set((await page.evaluate((id) => window.__points[id] || [], first))
    .filter(([status]) => status === "running").map(([, n]) => n))];
  check(seen.length >= 2, `job ${first}'s curve grew while it ran (point counts seen: ${seen.slice(0, 8).join(", ")}…)`);
  check(true, `job ${first} done with 200 points (one per PSO iteration)`);
  const meta = await page.textContent(`${card(first)} .gains`);
  check(/c=\S+\s+k1=\S+\s+k2=\S+/.test(meta), `job ${first} shows its best gains (${meta.trim()})`);
  const api = await (await fetch(`${base}/v1/jobs/${first}`)).json();
  check(api.status === "done" && api.result.evaluations === 6000, "the API agrees: done, 6000 evaluations");
  const xmax = await page.evaluate((sel) => document.querySelector(sel).dataset.xmax, card(first));
  check(Number(xmax) === 6000, `job ${first}'s x axis ends at its budget of 6000 evaluations (${xmax})`);
  const xticks = (await page.evaluate((sel) => document.querySelector(sel).dataset.xticks, card(first))).split(",").map(Number);
  check(xticks.at(-1) === 6000 && xticks.includes(1000) && xticks.every((v, i) => i === 0 || v > xticks[i - 1]),
        `job ${first}'s x axis labels its budget, 6000, at its end, after 1000 (ticks ${xticks.join(", ")})`);

  // Under the metrics, what tuner prints after them: the gains on a bound and the verdict, as the
  // job's result has them.
  await page.waitForFunction((sel) => document.querySelectorAll(`${sel} .notes p`).length >= 1, card(first), { timeout: 30_000 });
  const notes = await page.evaluate((sel) => Object.fromEntries([...document.querySelectorAll(`${sel} .notes p`)]
    .map((p) => [p.dataset.note, { text: p.textContent, warn: p.classList.contains("warn") }])), card(first));
  check(api.result.at_bound.length > 0 && notes.at_bound && api.result.at_bound.every((b) => notes.at_bound.text.includes(b)),
        `job ${first} names its gains on a bound (${notes.at_bound && notes.at_bound.text})`);
  const verdict = api.result.sensitivity.verdict;
  check(notes.verdict && notes.verdict.text === `verdict: ${verdict}` &&
        notes.verdict.warn === (api.result.sensitivity.fragile || api.result.sensitivity.narrow_dip),
        `job ${first} shows the sensitivity verdict, in red only when fragile or a narrow dip ("${notes.verdict && notes.verdict.text}")`);

  // 3. Cancel the other with its button once its curve has points.
  await page.waitForFunction((sel) => {
    const el = document.querySelector(sel);
    return el && el.dataset.status === "running" && Number(el.dataset.points || 0) >= 3;
  }, card(second), { timeout: 60_000 });
  await page.click(`${card(second)} .cancel-btn`);
  await page.waitForFunction((sel) => document.querySelector(sel).dataset.status === "cancelled", card(second), { timeout: 30_000 });
  const cancelled = await (await fetch(`${base}/v1/jobs/${second}`)).json();
  check(cancelled.status === "cancelled" && cancelled.result && cancelled.result.evaluations < 90000,
        `job ${second} cancelled from the page, best-so-far kept (${cancelled.result.evaluations} evaluations)`);
  check(await page.isHidden(`${card(second)} .cancel-btn`), "its cancel button is gone");
  const cancelledXmax = await page.evaluate((sel) => document.querySelector(sel).dataset.xmax, card(second));
  check(Number(cancelledXmax) === 90000, `the cancelled job's x axis still ends at its budget, 90000 (${cancelledXmax}): its curve stops short`);
  const cancelledTicks = (await page.evaluate((sel) => document.querySelector(sel).dataset.xticks, card(second))).split(",").map(Number);
  check(cancelledTicks.at(-1) === 90000 && !cancelledTicks.includes(100000),
        `the cancelled job's last x tick is its budget, 90000, not the decade past it (ticks ${cancelledTicks.join(", ")})`);

  // A cost too long for the y axis (hardware-robust's mean over eight plants) is not drawn cut at
  // both ends: the axis says "best cost", the card's tooltip the whole cost.
  const axis = await page.evaluate((sel) => {
    const chart = document.querySelector(`${sel} .chart`);
    const ctx = document.createElement("canvas").getContext("2d");
    ctx.font = "bold 12px system-ui, -apple-system, sans-serif";
    return { full: chart.dataset.ylabel, drawn: chart.dataset.yaxis, title: chart.title,
             width: ctx.measureText(chart.dataset.yaxis).width,
             plot: chart.querySelector(".u-over").getBoundingClientRect().height };
  }, card(second));
  check(/plant variants/.test(axis.full) && axis.drawn === "best cost" && axis.title === axis.full && axis.width <= axis.plot,
        `a long cost's y axis label fits its plot (${axis.width.toFixed(0)} of ${axis.plot.toFixed(0)} px: "${axis.drawn}"; tooltip "${axis.title}")`);

  // 4. A bad submission shows the server's message, naming the field.
  await page.fill("#f-max-evals", "300");
  await page.fill("#f-algo", "annealing");
  await page.click("#f-submit");
  await page.waitForFunction(() => document.querySelector("#submit-message").classList.contains("error"));
  const msg = await page.textContent("#submit-message");
  check(msg.includes("algo: unknown algorithm 'annealing'"), `a bad form shows "${msg}"`);
  await page.fill("#f-algo", "pso");

  // 5. A finished job's card: the curve at the card's full width, the cost named on its y axis
  // (the catalogue's words for the scenario's cost terms), the best gains' response and metrics
  // as the API serves them, and the API's response agreeing with the job's own result.
  const scenarios = (await (await fetch(`${base}/v1/scenarios`)).json()).scenarios;
  const trackingCost = scenarios.find((x) => x.name === "tracking").cost;
  check(trackingCost === "itae", `the catalogue names tracking's cost ("${trackingCost}")`);
  const geometry = await page.evaluate((sel) => {
    const el = document.querySelector(sel);
    return { card: el.clientWidth, chart: el.querySelector(".chart .uplot").getBoundingClientRect().width, ylabel: el.querySelector(".chart").dataset.ylabel, yaxis: el.querySelector(".chart").dataset.yaxis };
  }, card(first));
  check(geometry.chart >= 0.9 * geometry.card, `the curve spans the card (${Math.round(geometry.chart)} of ${geometry.card} px)`);
  check(geometry.ylabel === "best cost: itae" && geometry.yaxis === geometry.ylabel, `the y axis names the cost, drawn whole ("${geometry.yaxis}")`);
  await page.waitForFunction((sel) => Number(document.querySelector(sel).dataset.response || 0) > 0, card(first), { timeout: 30_000 });
  const response = await (await fetch(`${base}/v1/jobs/${first}/response`)).json();
  check(response.cost === api.result.best_cost && response.gains.every((g, i) => g === api.result.best_gains[i]),
        `the response endpoint re-simulates the job's best gains to its best cost (${response.cost})`);
  check(response.t.length <= 1000 && Math.abs(response.t[response.t.length - 1] - 10) < 1e-9 && response.theta.length === response.t.length,
        `the response is at most 1000 samples to the horizon (${response.t.length})`);
  const shown = await page.evaluate((sel) => Object.fromEntries([...document.querySelectorAll(`${sel} .metrics tr[data-metric]`)]
    .map((tr) => [tr.dataset.metric, tr.children[1].textContent])), card(first));
  check(Number(shown.itae) === Number(response.metrics.itae.toPrecision(5)) &&
        Number(shown.rmse) === Number(response.metrics.rmse.toPrecision(4)),
        `the card shows the metrics (ITAE ${shown.itae}, RMSE ${shown.rmse} rad)`);
  const notYet = await fetch(`${base}/v1/jobs/999999/response`);
  check(notYet.status === 404 && (await notYet.json()).field === "id", "no such job: 404 naming the id");

  // 6. The form's swarm, iterations, target and bounds reach the job; a bad bound marks its field.
  await page.selectOption("#f-controller", "smc");
  await page.selectOption("#f-scenario", "paper-nominal");
  await page.waitForSelector("#f-bound-c-lo");
  await page.fill("#f-max-evals", "50");
  await page.fill("#f-swarm", "10");
  await page.fill("#f-iterations", "5");
  await page.fill("#f-target", "1e-12");
  await page.fill("#f-bound-c-lo", "10");
  await page.fill("#f-bound-c-hi", "1");
  await page.click("#f-submit");
  await page.waitForFunction(() => document.querySelector("#submit-message").classList.contains("error"));
  const boundMsg = await page.textContent("#submit-message");
  check(boundMsg.startsWith("bounds.c:") && await page.evaluate(() => document.querySelector("#f-bound-c-lo").classList.contains("invalid")),
        `a bad bound is refused naming it ("${boundMsg}") and its input is marked`);
  await page.fill("#f-bound-c-lo", "1");
  await page.fill("#f-bound-c-hi", "");
  await page.click("#f-submit");
  await page.waitForFunction(() => /job \d+ queued/.test(document.querySelector("#submit-message").textContent));
  const third = Number((await page.textContent("#submit-message")).match(/job (\d+)/)[1]);
  const smcBox = (await (await fetch(`${base}/v1/controllers`)).json()).controllers.find((c) => c.name === "smc");
  const thirdJob = await (await fetch(`${base}/v1/jobs/${third}`)).json();
  const rq = thirdJob.request;
  check(rq.swarm === 10 && rq.iterations === 5 && rq.target === 1e-12 && rq.max_evals === 50 &&
        JSON.stringify(rq.bounds) === JSON.stringify({ c: [1, smcBox.upper[0]] }),
        `the form's fields reach the job (${JSON.stringify(rq)})`);
  await waitFor(async () => (await page.evaluate((sel) => {
    const el = document.querySelector(sel);
    return el && el.dataset.status === "done" && el.dataset.points === "5" && Number(el.dataset.response || 0) > 0;
  }, card(third))), `job ${third} to finish with 5 points (5 iterations of a swarm of 10) and its response`);
  check(true, `job ${third} done: 5 points, its response shown`);

  // 7. The compare chart: two ticked jobs' curves on one chart, with a legend entry each.
  await page.check(`${card(first)} .compare-box`);
  await page.check(`${card(third)} .compare-box`);
  await page.waitForFunction(() => document.querySelector("#compare-chart").dataset.series === "2");
  const legend = await page.evaluate(() => [...document.querySelectorAll("#compare-chart .u-legend .u-series")]
    .map((e) => e.textContent.trim()).filter((t) => t.startsWith("#")));
  check(legend.length === 2 && legend[0].startsWith(`#${first}`) && legend[1].startsWith(`#${third}`),
        `the compare chart holds both jobs (${legend.join(" | ")})`);
  const compareXmax = await page.evaluate(() => document.querySelector("#compare-chart").dataset.xmax);
  check(Number(compareXmax) === 6000, `the compare chart's x axis ends at the larger budget, 6000 (${compareXmax})`);
  const compareTicks = await page.evaluate(() => document.querySelector("#compare-chart").dataset.xticks);
  check(compareTicks.split(",").map(Number).at(-1) === 6000, `the compare chart labels 6000 at its end (ticks ${compareTicks})`);
  const lastX = await page.evaluate(() => {
    const [xs, , third] = state.compareChart.data;
    return xs[third.findLastIndex((y) => y !== null)];
  });
  check(lastX === 50, `job ${third}'s compared curve ends where the job ended, at 50 evaluations (${lastX})`);
  mkdirSync(artifacts, { recursive: true });
  await page.screenshot({ path: join(artifacts, "dashboard-result.png"), fullPage: true });
  console.log(`dashboard screenshot, finished jobs and the compare chart: ${join(artifacts, "dashboard-result.png")}`);
  await page.uncheck(`${card(third)} .compare-box`);
  await page.waitForFunction(() => document.querySelector("#compare-chart").dataset.series === "1");
  check(await page.isVisible("#compare-hint"), "one ticked job: the compare chart gives way to its hint");
  await page.fill("#f-swarm", "");
  await page.fill("#f-iterations", "");
  await page.fill("#f-target", "");
  await page.fill("#f-bound-c-lo", "");

  // 8. Ten live jobs at once (the server runs ten workers): every card's curve grows, the job
  // list and the health line keep updating, and the page holds one event stream.
  const ids = [];
  for (let i = 0; i < 10; i++) {
    const r = await fetch(`${base}/v1/jobs`, {
      method: "POST", headers: { "Content-Type": "application/json" },
      body: JSON.stringify({ controller: "stsmc", scenario: "hardware-robust", algo: "pso", seed: 100 + i, max_evals: 300000, time_limit: 90 }),
    });
    if (r.status !== 201) throw new Error(`submitting live job ${i}: HTTP ${r.status} ${await r.text()}`);
    ids.push((await r.json()).id);
  }
  const pointsOf = () => page.evaluate((ids) => ids.map((id) => {
    const el = document.querySelector(`.job[data-job-id="${id}"]`);
    return el && el.dataset.status === "running" ? Number(el.dataset.points || 0) : -1;
  }), ids);
  const before = await waitFor(async () => { const p = await pointsOf(); return p.every((n) => n >= 3) && p; },
    "all ten cards running with a curve", 60_000);
  const grown = await waitFor(async () => { const p = await pointsOf(); return p.every((n, i) => n >= before[i] + 5) && p; },
    "all ten curves to grow", 60_000);
  check(true, `ten live jobs, every curve grows (points ${before.join(",")} then ${grown.join(",")})`);
  await page.waitForFunction(() => /\b10 running\b/.test(document.querySelector("#health").textContent), null, { timeout: 30_000 });
  check(true, `the health line keeps updating: "${await page.textContent("#health")}"`);
  check(most.events <= 1, `at most one event stream in flight (most seen: ${most.events})`);
  mkdirSync(artifacts, { recursive: true });
  const liveShot = join(artifacts, "dashboard-live.png");
  await page.screenshot({ path: liveShot, fullPage: true });
  console.log(`dashboard screenshot, ten live jobs: ${liveShot}`);
  for (const id of ids) await page.click(`${card(id)} .cancel-btn`);
  await page.waitForFunction((ids) => ids.every((id) => document.querySelector(`.job[data-job-id="${id}"]`).dataset.status === "cancelled"),
    ids, { timeout: 30_000 });
  check(true, "the ten jobs cancelled from their buttons");
  check(most.list <= 1, `at most one job-list request in flight (most seen: ${most.list})`);

  await sleep(300);
  const shot = join(artifacts, "dashboard.png");
  await page.screenshot({ path: shot, fullPage: true });
  check(existsSync(shot), "screenshot written");
  console.log(`dashboard screenshot: ${shot}`);
  check(errors.length === 0, `no page errors${errors.length ? ": " + errors.join("; ") : ""}`);
  await context.close();
  context = null;
  server.kill("SIGTERM");
  await waitFor(() => server.exitCode !== null, "the server to stop", 20_000);
  check(server.exitCode === 0, "the server stopped cleanly on SIGTERM");
}

main().then(() => {
  clearTimeout(watchdog);
  console.log("1 passed, 0 failed");
  process.exit(0);
}).catch((e) => fail(e.stack || e.message));
