// The uee dashboard: a session's log records as they come (server-sent events), shown as the
// controller sees (signals, their bins), believes (posteriors) and does (settings, choices, holds).
(() => {
  "use strict";
  const token = new URLSearchParams(location.search).get("token") || "";
  const mode = document.body.dataset.mode; // "live" or "finished"
  // The figures' palette (Okabe & Ito), safe for colour-blind readers.
  const C = { blue: "#0072B2", orange: "#E69F00", sky: "#56B4E9", green: "#009E73", yellow: "#F0E442",
    vermillion: "#D55E00", purple: "#CC79A7", black: "#000000", grey: "#787878" };
  const CYCLE = [C.blue, C.orange, C.green, C.vermillion, C.purple, C.sky, C.black, C.yellow, C.grey];
  const GAINS = ["low", "mid", "high"];
  const MAPPINGS = ["visual", "mixed", "proprioceptive"];
  const SIGNALS = [["pupil_diameter", "pupil"], ["gaze_entropy", "gaze entropy"], ["gaze_hand_lead", "gaze-hand lead"],
    ["look_ahead_ratio", "look-ahead ratio"], ["task_success", "task"]];
  const $ = (id) => document.getElementById(id);

  let S;
  function reset() {
    S = { config: null, t0: null, lastLine: 0, gaze: [], hand: [], decisions: [], events: [], summary: null, health: null };
  }
  reset();

  function take(frame) {
    if (frame.health) { S.health = frame.health; return; }
    const r = frame.r;
    if (!r) return;
    if (r.kind === "header") { S.config = r.config; return; }
    if (r.kind === "summary") { S.summary = r; return; }
    if (r.kind === "event") { S.events.push(Object.assign({ line: S.lastLine }, r)); return; }
    if (r.kind !== "step") return;
    S.lastLine = r.line;
    if (r.input) {
      let s = null;
      try { s = JSON.parse(r.input); } catch (e) { s = null; }
      if (s && typeof s.t === "number") {
        if (S.t0 === null) S.t0 = s.t;
        if (s.stream === "gaze") S.gaze.push([s.t, num(s.x), num(s.y), num(s.pupil)]);
        else if (s.stream === "hand") S.hand.push([s.t, num(s.x), num(s.y)]);
      }
    }
    for (const o of r.outputs || []) {
      if (S.t0 === null) S.t0 = o.t - 1;
      S.decisions.push({ t: o.t, setting: o.setting, gain: o.gain, mapping: o.mapping, changed: o.changed,
        choice: o.choice_step, held: !!o.held, error: o.error || null, E: o.belief ? o.belief.E : null, W: o.belief ? o.belief.W : null,
        G: o.G || null, bins: o.bins || null, features: o.features || null, us: frame.us, line: r.line });
    }
  }
  const num = (v) => (typeof v === "number" ? v : null);

  // Charts.
  const charts = {};
  function chart(id, series, opts = {}) {
    const el = $(id);
    const width = Math.max(300, el.clientWidth || 600);
    const u = new uPlot({
      width, height: 150, legend: { live: false }, cursor: { drag: { x: false, y: false } },
      scales: Object.assign({ x: { time: false } }, opts.scales || {}),
      axes: [{ label: "s", size: 30 }, { size: 44 }],
      series: [{ label: "t" }].concat(series.map((s, k) => Object.assign({ stroke: CYCLE[k % CYCLE.length], width: 1.5,
        spanGaps: false, points: { show: false } }, s))),
    }, [[], ...series.map(() => [])], el);
    charts[id] = u;
    return u;
  }
  function ensureCharts() {
    if (charts.raw) return;
    chart("raw", [{ label: "gaze x", spanGaps: true }, { label: "gaze y", spanGaps: true },
      { label: "hand x", dash: [4, 3], spanGaps: true }, { label: "hand y", dash: [4, 3], spanGaps: true }]);
    chart("pupil", [{ label: "pupil" }]);
    chart("signals", SIGNALS.slice(0, 4).map(([, label]) => ({ label })));
    chart("belief-e", [{ label: "low" }, { label: "mid" }, { label: "high" }], { scales: { y: { range: [0, 1] } } });
    const types = S.config ? S.config.controller.types : [];
    chart("belief-w", types.map((w) => ({ label: `w ${w}` })), { scales: { y: { range: [0, 1] } } });
    chart("timeline", [{ label: "setting (3 gain + mapping)", paths: uPlot.paths.stepped({ align: 1 }) },
      { label: "held", stroke: C.vermillion, paths: uPlot.paths.points(), points: { show: true, size: 6 } }],
    { scales: { y: { range: [-0.5, 8.5] } } });
    chart("latency-chart", [{ label: "ms" }]);
    chart("quality", [{ label: "valid share" }], { scales: { y: { range: [0, 1] } } });
  }

  let scheduled = false;
  function soon() {
    if (!scheduled) { scheduled = true; setTimeout(() => { scheduled = false; render(); }, 100); }
  }

  function upTo(list, t, key = (x) => x[0]) {
    let lo = 0, hi = list.length;
    while (lo < hi) { const m = (lo + hi) >> 1; if (key(list[m]) <= t) lo = m + 1; else hi = m; }
    return lo;
  }

  function render() {
    if (!S.config) return;
    ensureCharts();
    const slider = $("cursor");
    const n = S.decisions.length;
    if (mode === "finished") {
      slider.max = String(Math.max(0, n - 1));
      if (slider.dataset.touched !== "yes") slider.value = slider.max;
    }
    const upto = mode === "finished" ? Math.min(n, Number(slider.value) + 1) : n;
    const ds = S.decisions.slice(0, upto);
    const last = ds[ds.length - 1];
    const tEnd = last ? last.t : (S.gaze.length ? S.gaze[S.gaze.length - 1][0] : 0);
    const rel = (t) => t - (S.t0 || 0);
    $("cursor-t").textContent = last ? `${rel(last.t).toFixed(1)} s, decision ${upto} of ${n}` : "";

    // Raw signals of the last minute before the view's end.
    const from = tEnd - 60;
    const g = S.gaze.slice(upTo(S.gaze, from), upTo(S.gaze, mode === "finished" ? tEnd : Infinity));
    const h = S.hand.slice(upTo(S.hand, from), upTo(S.hand, mode === "finished" ? tEnd : Infinity));
    const merged = g.map((s) => [rel(s[0]), s[1], s[2], null, null]).concat(h.map((s) => [rel(s[0]), null, null, s[1], s[2]]));
    merged.sort((a, b) => a[0] - b[0]);
    charts.raw.setData([0, 1, 2, 3, 4].map((k) => merged.map((r) => r[k])));
    charts.pupil.setData([g.map((s) => rel(s[0])), g.map((s) => s[3])]);

    const ts = ds.map((d) => rel(d.t));
    const feat = (k) => ds.map((d) => (d.features ? num(d.features[k]) : null));
    charts.signals.setData([ts, ...SIGNALS.slice(0, 4).map(([k]) => feat(k))]);
    charts["belief-e"].setData([ts, 0, 1, 2].length ? [ts, ...[0, 1, 2].map((k) => ds.map((d) => (d.E ? d.E[k] : null)))] : []);
    const types = S.config.controller.types;
    charts["belief-w"].setData([ts, ...types.map((_, k) => ds.map((d) => (d.W ? d.W[k] : null)))]);
    charts.timeline.setData([ts, ds.map((d) => d.setting), ds.map((d) => (d.error || d.held ? d.setting : null))]);
    charts["latency-chart"].setData([ts, ds.map((d) => (d.us == null ? null : d.us / 1000))]);
    charts.quality.setData([ts, ds.map((d) => (d.features && d.features.quality ? d.features.quality.valid_share : null))]);

    // What the controller does now.
    // The events up to the view's last decision (by the log's order: an event lies before the
    // first step record after it).
    const events = mode === "finished" && last ? S.events.filter((e) => e.line <= last.line) : S.events;
    const holdEvent = events.slice().reverse().find((e) => e.hold);
    const lastEvent = events[events.length - 1];
    const holding = last ? last.held : lastEvent && lastEvent.hold;
    if (last) {
      $("setting").textContent = `${last.gain} gain x ${last.mapping} mapping (setting ${last.setting})`;
      $("setting").dataset.setting = String(last.setting);
      $("last-t").textContent = `${rel(last.t).toFixed(1)} s`;
      $("latency").textContent = last.us == null ? "-" : `${(last.us / 1000).toFixed(2)} ms`;
    }
    $("decisions").textContent = String(ds.length);
    const held = $("held");
    if (last && last.error) { held.textContent = `held: ${last.error}`; held.dataset.held = "true"; }
    else if (holding) {
      held.textContent = holdEvent ? `held: ${holdEvent.event} (${holdEvent.about})` : "held";
      held.dataset.held = "true";
    }
    else { held.textContent = "choosing"; held.dataset.held = "false"; }
    const dwell = S.config.controller.dwell;
    let since = 0;
    for (let k = ds.length - 1; k >= 0 && !ds[k].choice; k--) since++;
    const lastChoice = ds.slice().reverse().find((d) => d.choice);
    $("dwell").textContent = lastChoice ? `in ${Math.max(0, dwell - since)} steps (dwell ${dwell})` : `dwell ${dwell}`;
    $("floor").textContent = S.config.controller.feedback_floor ? "on: gain mid or high" : "off";

    const status = $("status");
    if (S.summary) { status.textContent = `ended: ${S.summary.ended} (${S.summary.detail})`; status.className = ""; }
    else if (mode === "finished") { status.textContent = "finished (no summary: cut short)"; status.className = ""; }
    else if (held.dataset.held === "true") { status.textContent = "live, holding"; status.className = "held"; }
    else { status.textContent = "live"; status.className = "live"; }

    tables(last, lastChoice, events);
  }

  function row(cells, cls) {
    const tr = document.createElement("tr");
    if (cls) tr.className = cls;
    for (const c of cells) { const td = document.createElement("td"); td.textContent = c; tr.appendChild(td); }
    return tr;
  }
  const fmt = (v, d = 3) => (v == null ? "missing" : typeof v === "number" ? v.toFixed(d) : String(v));

  function tables(last, lastChoice, events) {
    const cal = S.config.calibration || {};
    const bins = $("bins").tBodies[0];
    bins.replaceChildren();
    SIGNALS.forEach(([k, label], i) => {
      const c = cal[k];
      const th = c ? c.thresholds.map((x) => fmt(c.low + x * (c.high - c.low))).join(", ") : "";
      const v = last && last.features ? last.features[k] : null;
      const b = last && last.bins ? last.bins[i] : null;
      bins.appendChild(row([label, fmt(v), b == null ? "none" : String(b), th]));
    });
    const gt = $("g").tBodies[0];
    gt.replaceChildren();
    if (lastChoice && lastChoice.G) {
      const entries = Object.entries(lastChoice.G).sort((a, b) => b[1] - a[1]);
      entries.forEach(([s, v], k) => {
        const i = Number(s);
        gt.appendChild(row([s, `${GAINS[Math.floor(i / 3)]} x ${MAPPINGS[i % 3]}`, fmt(v)], k === 0 ? "best" : ""));
      });
    }
    const q = $("quality-table").tBodies[0];
    q.replaceChildren();
    const ql = last && last.features ? last.features.quality : null;
    if (ql) {
      for (const [k, label] of [["samples", "samples"], ["valid_share", "valid share"], ["effective_rate", "effective rate (Hz)"],
        ["blinks", "blinks"], ["longest_gap", "longest gap (s)"]]) q.appendChild(row([label, fmt(ql[k])]));
    }
    const ht = $("health").tBodies[0];
    ht.replaceChildren();
    for (const s of (S.health && S.health.streams) || []) {
      ht.appendChild(row([`${s.stream} (${s.name})`, fmt(s.rate, 1), String(s.samples), String(s.dropped),
        fmt(s.offset_ms, 3), s.stale ? "stale" : "ok"]));
    }
    const et = $("events").tBodies[0];
    et.replaceChildren();
    for (const e of events.slice(-40).reverse()) {
      et.appendChild(row([fmt(e.at, 2), e.event, e.about, e.detail, e.hold ? "held" : ""]));
    }
  }

  // Controls.
  async function act(action, body) {
    const said = $("control-said");
    try {
      const r = await fetch(`/api/${action}`, { method: "POST", headers: { "X-UEE-Token": token, "Content-Type": "application/json" },
        body: body ? JSON.stringify(body) : "{}" });
      const j = await r.json();
      said.textContent = j.ok ? `${action}: done` : `${action}: ${j.error}`;
    } catch (e) { said.textContent = `${action}: ${e}`; }
  }
  $("mark").addEventListener("click", () => { const n = $("note").value; act("marker", { note: n }).then(() => { $("note").value = ""; }); });
  $("note").addEventListener("keydown", (e) => { if (e.key === "Enter") $("mark").click(); });
  $("pause").addEventListener("click", () => act("pause"));
  $("resume").addEventListener("click", () => act("resume"));
  let arm = 0;
  $("end").addEventListener("click", () => {
    if (Date.now() - arm < 5000) { act("end"); $("end").textContent = "end session"; arm = 0; return; }
    arm = Date.now();
    $("end").textContent = "press again to end the session";
  });
  $("cursor").addEventListener("input", () => { $("cursor").dataset.touched = "yes"; render(); });

  const es = new EventSource(`/events?token=${encodeURIComponent(token)}`);
  es.onopen = () => { reset(); $("status").textContent = mode === "live" ? "live" : "finished"; };
  es.onmessage = (m) => { try { take(JSON.parse(m.data)); } catch (e) { return; } soon(); };
  es.onerror = () => { if (!S.summary) $("status").textContent = "reconnecting"; };
  window.ueeDashboard = { state: () => S };
})();
