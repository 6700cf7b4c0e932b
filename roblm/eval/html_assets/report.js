"use strict";
// roblm report: the sample list (filters, pages) and a sample's page (#sample=N), from the JSON in #data.
const D = JSON.parse(document.getElementById("data").textContent);
const PAGE = 200;
let page = 0;
const $ = (id) => document.getElementById(id);
const esc = (s) => String(s === null || s === undefined ? "" : s).replace(/[&<>"]/g,
  (c) => ({ "&": "&amp;", "<": "&lt;", ">": "&gt;", '"': "&quot;" }[c]));
const uniq = (a) => [...new Set(a)].sort();
const badge = (c) => `<span class="cls cls-${esc(c)}" title="${esc(D.descriptions[c] || "")}">${esc(c)}</span>`;
const mark = (v) => v === null ? '<span class="muted">-</span>' : (v ? '<span class="ok">yes</span>' : '<span class="bad">no</span>');

function options(sel, pairs) {
  sel.innerHTML = '<option value="">all</option>' +
    pairs.map(([v, t]) => `<option value="${esc(v)}">${esc(t)}</option>`).join("");
}

function counts(key) {
  const n = {};
  for (const s of D.samples) n[s[key]] = (n[s[key]] || 0) + 1;
  return n;
}

function setup() {
  options($("f-run"), D.runs.map((r, i) => [String(i), r.label]));
  const nSplit = counts("split"), nType = counts("type"), nCls = counts("cls");
  options($("f-split"), uniq(D.samples.map((s) => s.split)).map((v) => [v, `${v} (${nSplit[v]})`]));
  options($("f-type"), uniq(D.samples.map((s) => s.type)).map((v) => [v, `${v} (${nType[v]})`]));
  options($("f-cls"), D.classes.filter((c) => nCls[c]).map((c) => [c, `${c} (${nCls[c]})`]));
  for (const id of ["f-run", "f-split", "f-type", "f-cls", "f-trial"]) {
    $(id).addEventListener(id === "f-trial" ? "input" : "change", () => { page = 0; renderList(); });
  }
  $("prev").addEventListener("click", () => { page = Math.max(0, page - 1); renderList(); });
  $("next").addEventListener("click", () => { page += 1; renderList(); });
  $("list").querySelector("tbody").addEventListener("click", (e) => {
    const tr = e.target.closest("tr[data-i]");
    if (tr) location.hash = "#sample=" + tr.dataset.i;
  });
}

function filtered() {
  const run = $("f-run").value, split = $("f-split").value, type = $("f-type").value, cls = $("f-cls").value;
  const trial = $("f-trial").value.trim();
  return D.samples.filter((s) => (run === "" || String(s.run) === run) && (split === "" || s.split === split) &&
    (type === "" || s.type === type) && (cls === "" || s.cls === cls) && (trial === "" || s.trial.includes(trial)));
}

function renderList() {
  const rows = filtered();
  const pages = Math.max(1, Math.ceil(rows.length / PAGE));
  page = Math.min(page, pages - 1);
  const shown = rows.slice(page * PAGE, (page + 1) * PAGE);
  $("count").textContent = `${rows.length} of ${D.samples.length} samples`;
  $("page").textContent = `page ${page + 1} of ${pages}`;
  $("prev").disabled = page === 0;
  $("next").disabled = page >= pages - 1;
  $("list").querySelector("tbody").innerHTML = shown.map((s) =>
    `<tr data-i="${s.i}" data-cls="${esc(s.cls)}" data-split="${esc(s.split)}" data-type="${esc(s.type)}">` +
    `<td>${s.i}</td><td>${esc(D.runs[s.run].label)}</td><td>${esc(s.split)}</td><td>${esc(s.type)}</td>` +
    `<td>${esc(s.trial)} / ${s.ann}${s.k ? " #" + s.k : ""}</td><td>${esc(s.goal)}</td><td>${badge(s.cls)}</td>` +
    `<td>${mark(s.success)}</td><td>${mark(s.em)}</td></tr>`).join("");
}

function stepRows(s) {
  return s.aligned.map(([p, t], row) => {
    const st = p === null ? null : s.steps[p];
    const outcome = st ? (st[0] ? '<span class="ok">ok</span>' : `<span class="bad">${esc(st[1] || "failed")}</span>`)
      : (p === null ? "" : '<span class="muted">not executed</span>');
    return `<tr data-step="${p === null ? "" : p}" class="${st && !st[0] ? "step-bad" : ""}">` +
      `<td>${p === null ? "" : p}</td><td>${p === null ? '<span class="muted">(missing)</span>' : esc(s.pred[p])}</td>` +
      `<td>${outcome}</td><td class="muted">${esc(st ? st[2] : "")}</td>` +
      `<td>${t === null ? "" : t}</td><td>${t === null ? '<span class="muted">(extra)</span>' : esc(s.truth[t])}</td></tr>`;
  }).join("");
}

function turnRows(s) {
  return s.turns.map(([action, thought, read, ok, reason, obs], k) =>
    `<tr data-step="${k}" class="${ok ? "" : "step-bad"}"><td>${k}</td><td>${thought ? `<div class="muted">think: ${esc(thought)}</div>` : ""}` +
    `<code>${esc(action)}</code>${read && read !== action ? ` <span class="muted">read as</span> <code>${esc(read)}</code>` : ""}</td>` +
    `<td>${ok ? '<span class="ok">ok</span>' : `<span class="bad">${esc(reason || "failed")}</span>`}</td>` +
    `<td><pre class="obs">${esc(obs)}</pre></td></tr>`).join("");
}

function mapSvg(s) {
  const fp = D.floor_plans[s.fp];
  if (!fp) return '<p class="muted">No map: the floor plan\'s layout files were not found when the report was made.</p>';
  const c = fp.cell, xs = fp.grid.map((g) => g[0] * c), zs = fp.grid.map((g) => g[1] * c);
  for (const r of fp.receptacles.concat(s.touched)) { xs.push(r[1]); zs.push(r[2]); }
  const x0 = Math.min(...xs) - 0.5, x1 = Math.max(...xs) + 1.3, z0 = Math.min(...zs) - 0.5, z1 = Math.max(...zs) + 0.5;
  // THOR's z grows away from the agent's start view: drawn upwards (y = -z)
  const cells = fp.grid.map((g) => `<rect class="cell" x="${g[0] * c - c / 2}" y="${-g[1] * c - c / 2}" width="${c * 0.94}" height="${c * 0.94}"/>`).join("");
  const recs = fp.receptacles.map((r) => `<rect class="rec" x="${r[1] - 0.06}" y="${-r[2] - 0.06}" width=".12" height=".12"><title>${esc(r[0])}</title></rect>` +
    `<text x="${r[1] + 0.08}" y="${-r[2]}">${esc(r[0])}</text>`).join("");
  const objs = s.touched.map((o) => `<circle class="obj" cx="${o[1]}" cy="${-o[2]}" r=".07"><title>${esc(o[0])}</title></circle>` +
    `<text x="${o[1] + 0.08}" y="${-o[2] + 0.12}">${esc(o[0])}</text>`).join("");
  const start = s.start ? `<circle class="start" cx="${s.start[0]}" cy="${-s.start[1]}" r=".1"><title>start</title></circle>` : "";
  return `<svg class="map" id="map" width="560" height="${Math.round(560 * (z1 - z0) / (x1 - x0))}" ` +
    `viewBox="${x0} ${-z1} ${x1 - x0} ${z1 - z0}">${cells}${recs}${objs}${start}` +
    `<polyline class="path" id="path" points=""/><circle class="agent" id="agent" r=".09" cx="0" cy="0" visibility="hidden"/></svg>`;
}

function poses(s) {
  const out = [];
  let last = s.start;
  s.steps.forEach((st) => { if (st[3]) last = st[3]; out.push(last); });
  return out;
}

function showStep(s, k) {
  const ps = poses(s), pts = [];
  if (s.start) pts.push(s.start);
  // the cells each navigation walked through (rows written before they were recorded: the stops alone)
  for (let j = 0; j < k && j < ps.length; j++) {
    const walk = s.steps[j][4];
    if (walk) for (let q = 0; q + 1 < walk.length; q += 2) pts.push([walk[q], walk[q + 1]]);
    if (ps[j]) pts.push(ps[j]);
  }
  const path = $("path"), agent = $("agent");
  if (path) path.setAttribute("points", pts.map((p) => `${p[0]},${-p[1]}`).join(" "));
  const at = pts[pts.length - 1];
  if (agent && at) { agent.setAttribute("cx", at[0]); agent.setAttribute("cy", -at[1]); agent.setAttribute("visibility", "visible"); }
  document.querySelectorAll("#steps tr[data-step]").forEach((tr) =>
    tr.classList.toggle("step-now", tr.dataset.step !== "" && Number(tr.dataset.step) === k - 1));
  $("step-label").textContent = k === 0 ? "start" : `after step ${k - 1}: ${s.pred[k - 1] || ""}`;
}

function renderSample(i) {
  const s = D.samples[i];
  const ctx = s.context === null ? '<p class="muted">No context: the run read none, or its prepared data folder is gone.</p>'
    : `<pre>${esc(D.contexts[s.context])}</pre>`;
  $("sample").innerHTML = `<p><a href="#">&larr; all samples</a></p>` +
    `<h2>${esc(s.trial)} / annotation ${s.ann}${s.k ? " / plan " + s.k : ""} ${badge(s.cls)}</h2>` +
    `<p>${esc(D.runs[s.run].label)} &middot; ${esc(s.split)} &middot; ${esc(s.type)} &middot; ${esc(s.fp)} &middot; ` +
    `success ${mark(s.success)} &middot; exact match ${mark(s.em)} &middot; extra steps ${s.extra === null ? "-" : s.extra}` +
    ` &middot; missing steps ${s.missing === null ? "-" : s.missing}</p>` +
    `<p><b>Goal:</b> ${esc(s.goal)}</p>` +
    (s.reason ? `<p><b>First failure:</b> ${esc(s.reason)}</p>` : "") +
    (s.error ? `<p class="bad">Error: ${esc(s.error)}</p>` : "") +
    `<details><summary>Context</summary>${ctx}</details>` +
    (s.answer !== null ? `<div class="cols" id="answer"><div><h3>Answer as written (${esc(s.form || "?")})</h3>` +
      `<pre class="raw">${esc(s.answer)}</pre></div><div><h3>Read as</h3><ol start="0">` +
      `${s.pred.map((p) => `<li><code>${esc(p)}</code></li>`).join("") || '<li class="muted">(no step)</li>'}</ol>` +
      (s.skipped.length ? `<p class="muted">Skipped or read together:</p><ul>${s.skipped.map((e) => `<li>${esc(e)}</li>`).join("")}</ul>` : "") +
      `</div></div>` :
      (s.generated !== null ? `<details><summary>Generated text</summary><pre>${esc(s.generated)}</pre></details>` : "")) +
    (s.turns.length ? `<div class="cols"><div><h3>The episode, turn by turn</h3><table class="tbl" id="steps"><thead><tr><th>#</th>` +
      `<th>action</th><th>outcome</th><th>observation</th></tr></thead><tbody>${turnRows(s)}</tbody></table></div>` :
    `<div class="cols"><div><h3>Plan against the expert's</h3><table class="tbl" id="steps"><thead><tr><th>#</th>` +
    `<th>predicted step</th><th>outcome</th><th>instance</th><th>#</th><th>expert step</th></tr></thead>` +
    `<tbody>${stepRows(s)}</tbody></table></div>`) +
    `<div><h3>Floor plan</h3><p><input type="range" id="step" min="0" max="${s.steps.length}" value="${s.steps.length}"> ` +
    `<span id="step-label"></span></p>${mapSvg(s)}<p class="muted">grey cells: where the agent can stand; ` +
    `blue squares: receptacles; orange: objects the plan acted on (where they started); green: start; red: the path the agent's navigation walked, to where each step left it.</p></div></div>`;
  const slider = $("step");
  slider.addEventListener("input", () => showStep(s, Number(slider.value)));
  showStep(s, s.steps.length);
}

function route() {
  const m = location.hash.match(/^#sample=(\d+)$/);
  const i = m ? Number(m[1]) : -1;
  const onSample = i >= 0 && i < D.samples.length;
  $("index").hidden = onSample;
  $("sample").hidden = !onSample;
  if (onSample) { renderSample(i); window.scrollTo(0, 0); }
}

setup();
renderList();
window.addEventListener("hashchange", route);
route();
