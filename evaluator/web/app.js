// The dashboard page: one panel per run (GET /api/runs), filled from the JSON
// endpoints and kept current by Server-Sent Events (/api/events). Charts are
// uPlot (vendored, evaluator/web/vendor/). Elements carry data-* attributes
// with the raw values (tests/dashboard/ reads them).
"use strict";

const runs = new Map();  // name -> {el, columns, rows, plots}

// Element helper: tag, attributes, children.
function h(tag, attrs = {}, ...children) {
  const e = document.createElement(tag);
  for (const [k, v] of Object.entries(attrs)) {
    if (k === "text") e.textContent = v;
    else e.setAttribute(k, v);
  }
  for (const c of children) e.append(c);
  return e;
}

// A number as shown: 6 significant digits (the raw value is in data-value).
function fmt(v) {
  if (v === null || v === undefined) return "–";
  if (typeof v !== "number") return String(v);
  return Number.isInteger(v) ? String(v) : String(Number(v.toPrecision(6)));
}

async function getJson(url) {
  const r = await fetch(url, {cache: "no-store"});
  if (!r.ok) throw new Error(url + ": " + r.status);
  return r.json();
}

function runPanel(info) {
  const el = h("section", {class: "run", "data-run": info.name, "data-points": "0"});
  el.innerHTML = `
    <h2><span class="name"></span> <span class="status" data-state="">…</span></h2>
    <div class="reason"></div><div class="meta"></div><div class="current"></div>
    <div class="nodata">no data yet</div>
    <div class="errors"></div>
    <div class="charts"><div class="chart-episode"></div><div class="chart-return"></div><div class="chart-samples"></div><div class="chart-return-samples"></div></div>
    <div class="panels">
      <div><h3>latest evaluation</h3><table class="latest"></table></div>
      <div><h3>learner (dds.json)</h3><table class="counters"></table>
           <h3>actors (trajectories used /s)</h3><table class="rates"></table></div>
      <div><h3>processes on DDS</h3><table class="peers"></table>
           <h3>faults and restarts</h3><ul class="events"></ul></div>
    </div>
    <div class="finished" hidden><h3>success table (summary.json)</h3><table class="success"></table>
      <h3>switch figure</h3><img class="switch" alt="switch figure"></div>`;
  el.querySelector(".name").textContent = info.name;
  el.querySelector(".meta").textContent = info.dir ? "run directory " + info.dir : "DDS only";
  document.getElementById("runs").append(el);
  const run = {el, columns: [], rows: [], plots: null};
  runs.set(info.name, run);
  return run;
}

function col(run, name) { return run.columns.indexOf(name); }

// Vertical lines where the stage changes (uPlot draw hook).
function stageLines(run) {
  return (u) => {
    const s = col(run, "stage"), x = col(run, "global_episode");
    if (s < 0) return;
    const ctx = u.ctx;
    ctx.save();
    ctx.strokeStyle = "#999";
    ctx.setLineDash([4, 4]);
    for (let i = 1; i < run.rows.length; ++i) {
      if (run.rows[i][s] === run.rows[i - 1][s]) continue;
      const px = u.valToPos(run.rows[i][x], "x", true);
      ctx.beginPath();
      ctx.moveTo(px, u.bbox.top);
      ctx.lineTo(px, u.bbox.top + u.bbox.height);
      ctx.stroke();
    }
    ctx.restore();
  };
}

function makePlots(run) {
  const width = Math.min(860, run.el.clientWidth - 20 || 600);
  const opts = (title, xlabel, series, yrange) => ({
    title, width, height: 200,
    scales: {x: {time: false}, y: yrange ? {range: yrange} : {}},
    axes: [{label: xlabel}, {}],
    series: [{label: xlabel}, ...series],
  });
  const empty = (n) => Array.from({length: n}, () => []);
  const p1 = new uPlot(opts("success against episode", "episode",
    [{label: "success", stroke: "#36c"}, {label: "verified", stroke: "#393"}], [0, 1]),
    empty(3), run.el.querySelector(".chart-episode"));
  const p2 = new uPlot(opts("mean return ± std", "episode",
    [{label: "mean return", stroke: "#c60"}, {label: "− std", stroke: "#dca", dash: [4, 4]},
     {label: "+ std", stroke: "#dca", dash: [4, 4]}]),
    empty(4), run.el.querySelector(".chart-return"));
  const p3 = new uPlot(opts("success against training samples", "env steps",
    [{label: "success", stroke: "#36c"}, {label: "verified", stroke: "#393"}], [0, 1]),
    empty(3), run.el.querySelector(".chart-samples"));
  const p4 = new uPlot(opts("mean return ± std against training samples", "env steps",
    [{label: "mean return", stroke: "#c60"}, {label: "− std", stroke: "#dca", dash: [4, 4]},
     {label: "+ std", stroke: "#dca", dash: [4, 4]}]),
    empty(4), run.el.querySelector(".chart-return-samples"));
  for (const p of [p1, p2]) p.hooks.draw = [stageLines(run)];
  run.plots = [p1, p2, p3, p4];
}

function drawCurve(run) {
  const n = run.rows.length;
  run.el.setAttribute("data-points", String(n));
  run.el.querySelector(".nodata").hidden = n > 0;
  if (n === 0) return;
  if (!run.plots) makePlots(run);
  const c = (name) => run.rows.map((r) => r[col(run, name)]);
  const ep = c("global_episode"), ret = c("mean_return"), sd = c("std_return");
  const d1 = [ep, c("success"), c("verified_success")];
  run.plots[0].setData(d1);
  const d2 = [ep, ret, ret.map((v, i) => v - sd[i]), ret.map((v, i) => v + sd[i])];
  run.plots[1].setData(d2);
  run.plots[2].setData([c("env_steps"), c("success"), c("verified_success")]);
  run.plots[3].setData([c("env_steps"), ret, d2[2], d2[3]]);
  // The latest row, every column by eval.csv's name.
  const last = run.rows[n - 1];
  const t = run.el.querySelector("table.latest");
  t.replaceChildren(...run.columns.map((name, i) =>
    h("tr", {"data-col": name, "data-value": String(last[i])}, h("th", {text: name}), h("td", {text: fmt(last[i])}))));
  t.setAttribute("data-global-episode", String(last[col(run, "global_episode")]));
  const at = (name) => last[col(run, name)];
  run.el.querySelector(".current").textContent =
    `current: stage ${at("stage")} (F = ${fmt(at("bound"))}), episode ${at("episode")}, global episode ${at("global_episode")}`;
}

function onEval(d) {
  const run = runs.get(d.run);
  if (!run) return;
  run.columns = d.columns;
  if (d.from === 0) run.rows = d.rows.slice();
  else if (d.from <= run.rows.length) run.rows = run.rows.slice(0, d.from).concat(d.rows);
  else return fetchEval(d.run);  // a gap: read what is missing
  drawCurve(run);
}

function table(el, pairs) {
  el.replaceChildren(...pairs.map(([k, v]) =>
    h("tr", {"data-key": k, "data-value": String(v)}, h("th", {text: k}), h("td", {text: fmt(v)}))));
}

function onDds(d) {
  const run = runs.get(d.run);
  if (!run) return;
  const s = d.stats;
  const keys = ["trajectories", "used", "stale", "rejected", "updates_per_env_step",
                "mean_staleness", "max_staleness", "publications", "max_actors", "lost",
                "max_foreign_writers"];
  const counters = s ? keys.map((k) => [k, s[k]]) : [["dds.json", "not yet"]];
  if (s && s.last_rejection) counters.splice(4, 0, ["last rejection", s.last_rejection]);
  for (const [reason, n] of Object.entries((s && s.rejected_by_reason) || {}))
    counters.splice(4, 0, [`rejected: ${reason}`, n]);
  for (const [name, n] of Object.entries((s && s.foreign_writers) || {}))
    counters.push([`foreign writer '${name}': trajectories`, n]);
  if (d.evaluator) counters.push(["evaluator: skipped", d.evaluator.skipped],
                                 ["evaluator: learner restarts", d.evaluator.rewinds]);
  table(run.el.querySelector("table.counters"), counters);
  const used = s ? s.used_per_actor : {};
  const rates = run.el.querySelector("table.rates");
  rates.replaceChildren(h("tr", {}, h("th", {text: "actor"}), h("th", {text: "used"}), h("th", {text: "/s"})),
    ...Object.keys(used).map((id) => h("tr", {"data-actor": id},
      h("th", {text: id}), h("td", {text: fmt(used[id])}), h("td", {text: s.running ? fmt(d.actor_rates[id] ?? 0) : "–"}))));
  const peers = run.el.querySelector("table.peers");
  if (!d.dds) peers.replaceChildren(h("tr", {}, h("td", {text: "not watching DDS (serve --run-id)"})));
  else peers.replaceChildren(h("tr", {}, ...["process", "alive", "lost", "restarts"].map((x) => h("th", {text: x}))),
    ...d.peers.map((p) => h("tr", {"data-role": p.role, "data-alive": p.alive, "data-lost": p.lost,
                                   "data-restarts": p.restarts, class: p.lost ? "fault" : ""},
      h("th", {text: p.role}), h("td", {text: p.alive}), h("td", {text: p.lost}), h("td", {text: p.restarts}))));
  const words = {joined: "joined", left: "left", lost: "LOST (lease expired: killed or cut off)"};
  run.el.querySelector("ul.events").replaceChildren(...d.events.slice().reverse().map((e) =>
    h("li", {"data-kind": e.kind, "data-role": e.role,
             text: `${e.seconds.toFixed(1)} s: ${e.role} ${words[e.kind] || e.kind}`})));
}

function onStatus(d) {
  const run = runs.get(d.run);
  if (!run) return;
  const st = run.el.querySelector(".status");
  st.textContent = d.state;
  st.setAttribute("data-state", d.state);
  run.el.querySelector(".reason").textContent = d.reason;
  const c = d.config;
  run.el.querySelector(".meta").textContent = (d.dir ? "run directory " + d.dir : "DDS only") +
    (c ? ` · ${c.algo} ${c.from}→${c.to} · F = ${c.bounds.join(", ")} · ${c.episodes} episodes per bound · seed ${c.seed}` : "");
  run.el.querySelector(".errors").textContent =
    Object.entries(d.errors).map(([f, why]) => `${f}: ${why}`).join("; ");
  const fin = run.el.querySelector(".finished");
  fin.hidden = !d.summary;
  if (d.summary) {
    const cols = ["bound", "success", "verified_success", "episodes", "env_steps", "episodes_to_90", "mean_return"];
    run.el.querySelector("table.success").replaceChildren(
      h("tr", {}, ...cols.map((x) => h("th", {text: x}))),
      ...d.summary.stages.map((s) => h("tr", {"data-bound": String(s.bound)},
        ...cols.map((x) => h("td", {"data-col": x, "data-value": String(s[x]), text: fmt(s[x])})))));
  }
  const img = run.el.querySelector("img.switch");
  img.hidden = !d.switch_png;
  if (d.switch_png && !img.getAttribute("src"))
    img.src = `/api/runs/${encodeURIComponent(d.run)}/switch.png`;
}

async function fetchEval(name) {
  const run = runs.get(name);
  onEval(await getJson(`/api/runs/${encodeURIComponent(name)}/eval?from=${run.rows.length}`));
}

async function refresh(name) {
  const base = `/api/runs/${encodeURIComponent(name)}`;
  const [ev, dds, status] = await Promise.all(
    [getJson(base + "/eval"), getJson(base + "/dds"), getJson(base + "/status")]);
  onEval(ev);
  onDds(dds);
  onStatus(status);
}

async function main() {
  const list = await getJson("/api/runs");
  document.getElementById("loading").remove();
  for (const info of list) runPanel(info);
  const conn = document.getElementById("connection");
  const es = new EventSource("/api/events");
  const handle = (f) => (e) => { try { f(JSON.parse(e.data)); } catch (err) { console.error(err); } };
  es.addEventListener("eval", handle(onEval));
  es.addEventListener("dds", handle(onDds));
  es.addEventListener("status", handle(onStatus));
  // (Re)connected: read everything again, so nothing pushed meanwhile is missed.
  es.onopen = () => {
    conn.textContent = "live";
    conn.setAttribute("data-state", "live");
    for (const name of runs.keys()) refresh(name).catch(console.error);
  };
  es.onerror = () => {
    conn.textContent = "reconnecting";
    conn.setAttribute("data-state", "reconnecting");
  };
  for (const name of runs.keys()) await refresh(name);
}

main().catch((e) => {
  document.getElementById("runs").textContent = "cannot load the runs: " + e.message;
});
