// swarmnav viewer: playback glue around Plotly (scatter3d / mesh3d). Data come from the JSON
// block #swarm-data written by swarmnav.viewer; agent 0 is the leader. No network access:
// plotly.js itself is in the page, gzip-compressed (#plotly-js), unpacked here first.
(async function () {
  "use strict";
  async function loadPlotly() {
    const packed = atob(document.getElementById("plotly-js").textContent.trim());
    const bytes = new Uint8Array(packed.length);
    for (let i = 0; i < packed.length; i++) bytes[i] = packed.charCodeAt(i);
    const stream = new Blob([bytes]).stream().pipeThrough(new DecompressionStream("gzip"));
    const script = document.createElement("script");
    script.textContent = await new Response(stream).text();
    document.head.appendChild(script); // an inline script runs at once
  }
  await loadPlotly();
  const D = JSON.parse(document.getElementById("swarm-data").textContent);
  const A = D.shown.length; // displayed agents (leader first)
  const F = D.times.length; // displayed frames
  const NONE = 65535;

  function u16(b64) {
    const bin = atob(b64);
    const bytes = new Uint8Array(bin.length);
    for (let i = 0; i < bin.length; i++) bytes[i] = bin.charCodeAt(i);
    return new Uint16Array(bytes.buffer);
  }

  const posQ = u16(D.positions.data);
  const ratioQ = {};
  for (const name of Object.keys(D.ratios)) ratioQ[name] = u16(D.ratios[name].data);

  function ratio(name, frame, agent) {
    const q = ratioQ[name][frame * A + agent];
    return q === NONE ? NaN : q * D.ratios[name].step;
  }

  function coord(frame, agent, c) {
    return D.positions.lo[c] + posQ[(frame * A + agent) * 3 + c] * D.positions.step[c];
  }

  // ---- time -> frame ----
  const t0 = D.times[0];
  const tEnd = D.times[F - 1];
  function frameAt(t) {
    let lo = 0, hi = F - 1;
    if (t <= D.times[0]) return [0, 0];
    if (t >= D.times[F - 1]) return [F - 1, 0];
    while (hi - lo > 1) {
      const mid = (lo + hi) >> 1;
      if (D.times[mid] <= t) lo = mid; else hi = mid;
    }
    return [lo, (t - D.times[lo]) / (D.times[lo + 1] - D.times[lo])];
  }

  function positionsAt(t) {
    const [k, a] = frameAt(t);
    const k1 = Math.min(k + 1, F - 1);
    const out = new Float64Array(A * 3);
    for (let i = 0; i < A; i++) {
      for (let c = 0; c < 3; c++) {
        const p0 = coord(k, i, c);
        out[i * 3 + c] = a > 0 ? p0 + a * (coord(k1, i, c) - p0) : p0;
      }
    }
    return out;
  }

  // ---- state ----
  const state = { t: t0, playing: false, speed: 1, indicator: "distance", trail: 20,
                  links: true, spheres: true, follow: true, selected: -1, draws: 0, fps: 0 };

  const speeds = [0.25, 0.5, 1, 2, 5, 10, 20, 50, 100, 200, 500];
  const speedSelect = document.getElementById("speed");
  for (const s of speeds) {
    const o = document.createElement("option");
    o.value = String(s); o.textContent = s + "\u00d7";
    speedSelect.appendChild(o);
  }
  state.speed = speeds.reduce((b, s) =>
    Math.abs(Math.log(s / D.default_speed)) < Math.abs(Math.log(b / D.default_speed)) ? s : b);
  speedSelect.value = String(state.speed);

  // ---- colours ----
  const CMIN = -0.1, CMAX = 1.2;
  const GRAY = "#bdbdbd", RED = "#d62728";
  const VIRIDIS = ["#440154", "#3b528b", "#21918c", "#5ec962", "#fde725"];
  function ratioScale() {
    const at = (v) => (v - CMIN) / (CMAX - CMIN);
    const scale = [[0, GRAY], [at(-0.001), GRAY]];
    VIRIDIS.forEach((c, i) => scale.push([at(i / (VIRIDIS.length - 1)), c]));
    scale.push([at(1.0) + 1e-6, RED], [1, RED]);
    return scale;
  }
  const RATIO_SCALE = ratioScale();
  // the figures' colour of each follower, as a scale over follower numbers
  const PALETTE = { colorscale: D.palette.colorscale, cmin: D.palette.cmin,
                    cmax: D.palette.cmax };
  const INDICATOR_TITLES = { distance: "r/\u03c1", speed: "|u|/U<sub>L</sub>",
                             accel: "|du/dt|/A" };

  // ---- static per-follower text ----
  // labels of D.param_names: rho, rho', rho'', rho''' (m), U (m/s), A (m/s^2), k, sigma
  const PARAM_LABELS = ["\u03c1 [m]", "\u03c1' [m]", "\u03c1'' [m]", "\u03c1''' [m]", "U [m/s]",
                        "A [m/s\u00b2]", "k", "\u03c3"];
  function fmt(v, digits) {
    return Number.isFinite(v) ? v.toFixed(digits === undefined ? 3 : digits) : "-";
  }
  function num(v) { return String(Number(v.toPrecision(4))); } // 4 significant digits
  function agentName(i) { return i === 0 ? "leader" : "follower " + D.shown[i]; }
  const hoverText = [];
  for (let i = 1; i < A; i++) {
    const p = D.params[i].map(num);
    hoverText.push(
      "<b>follower " + D.shown[i] + "</b><br>" +
      "\u03c1=" + p[0] + " m, \u03c1'=" + p[1] + " m, \u03c1''=" + p[2] + " m, \u03c1'''=" + p[3] +
      " m<br>U=" + p[4] + " m/s, A=" + p[5] + " m/s\u00b2, k=" + p[6] + ", \u03c3=" + p[7]);
  }

  function targetAt(i, t) {
    const ts = D.t_select[i];
    return ts !== null && ts <= t ? D.target[i] : -1;
  }

  const SPHERE = window.swarmParts.sphere(); // a unit sphere for mesh3d
  const SPHERE_NAMES = ["\u03c1 (sensing)", "\u03c1' (outer)", "\u03c1'' (inner)",
                        "\u03c1\u0027\u0027\u0027 (closest to its target)"];
  const SPHERE_COLORS = ["#1f77b4", "#ff7f0e", "#2ca02c", "#9467bd"];
  const SPHERE_OPACITY = [0.10, 0.14, 0.20, 0.30];

  // ---- traces ----
  const markerSize = A <= 60 ? 7 : A <= 1500 ? 3.5 : 2;
  const traces = [
    { type: "scatter3d", mode: "markers", name: "followers", x: [], y: [], z: [],
      text: hoverText, customdata: [],
      hovertemplate: "%{text}<br>target: %{customdata[0]}<br>r = %{customdata[1]} m, " +
        "r/\u03c1 = %{customdata[2]}<br>|u|/U<sub>L</sub> = %{customdata[3]}<br>" +
        "|du/dt|/A = %{customdata[4]}<extra></extra>",
      marker: { size: markerSize, line: { width: 0 } } },
    { type: "scatter3d", mode: "markers", name: "leader", x: [], y: [], z: [],
      hovertemplate: "<b>leader</b><br>U<sub>L</sub> = " + D.leader_speed_bound.toFixed(4) +
        " m/s<extra></extra>",
      marker: { size: markerSize + 5, color: "black", symbol: "diamond" } },
    { type: "scatter3d", mode: "lines", name: "trails", x: [], y: [], z: [], showlegend: false,
      hoverinfo: "skip", line: { width: 2, color: "#7f7f7f" }, opacity: 0.8 },
    { type: "scatter3d", mode: "lines", name: "leader path", x: [], y: [], z: [],
      hoverinfo: "skip", line: { width: 5, color: "black" } },
    { type: "scatter3d", mode: "lines", name: "target links", x: [], y: [], z: [],
      hoverinfo: "skip", line: { width: 2, color: "#7f7f7f" } },
    { type: "scatter3d", mode: "markers", name: "selected", x: [], y: [], z: [],
      hoverinfo: "skip", showlegend: false,
      marker: { size: markerSize + 10, color: "rgba(0,0,0,0)",
                line: { width: 3, color: "#d62728" } } },
  ];
  const LABELS = A - 1 <= D.label_agents;
  const LABEL_TRACE = traces.length;
  traces.push({ type: "scatter3d", mode: "text", name: "follower numbers", x: [], y: [], z: [],
                text: D.shown.slice(1).map(String), textposition: "top center",
                textfont: { size: 10, color: "#333" }, hoverinfo: "skip", showlegend: false,
                visible: LABELS });
  const SPHERE0 = traces.length;
  for (let s = 0; s < 4; s++) {
    traces.push({ type: "mesh3d", name: SPHERE_NAMES[s], x: [], y: [], z: [],
                  i: SPHERE.i, j: SPHERE.j, k: SPHERE.k, color: SPHERE_COLORS[s],
                  opacity: SPHERE_OPACITY[s], hoverinfo: "skip", showlegend: true,
                  flatshading: true, visible: false });
  }

  const layout = {
    margin: { l: 0, r: 0, t: 0, b: 0 },
    uirevision: "keep",
    showlegend: true,
    legend: { x: 0.01, y: 0.99, bgcolor: "rgba(255,255,255,0.7)" },
    scene: {
      uirevision: "keep",
      xaxis: { title: { text: "x [m]" }, range: D.range[0], autorange: false },
      yaxis: { title: { text: "y [m]" }, range: D.range[1], autorange: false },
      zaxis: { title: { text: "z [m]" }, range: D.range[2], autorange: false },
      aspectmode: "manual",
      aspectratio: { x: D.aspect[0], y: D.aspect[1], z: D.aspect[2] },
      camera: { eye: { x: 1.2, y: -1.3, z: 0.7 } },
    },
  };

  function trailData(t) {
    const xs = [], ys = [], zs = [], cs = [];
    const [k] = frameAt(t);
    const kFrom = frameAt(t - state.trail)[0];
    const stride = Math.max(1, Math.ceil((k - kFrom) / D.trail_points));
    for (const i of D.trail_agents) {
      for (let f = kFrom; f <= k; f += stride) {
        xs.push(coord(f, i, 0)); ys.push(coord(f, i, 1)); zs.push(coord(f, i, 2));
        cs.push(D.shown[i]);
      }
      xs.push(null); ys.push(null); zs.push(null); cs.push(D.shown[i]);
    }
    return { xs, ys, zs, cs };
  }

  function leaderPath(t, pos) {
    const [k] = frameAt(t);
    const stride = Math.max(1, Math.ceil(k / 600));
    const xs = [], ys = [], zs = [];
    for (let f = 0; f <= k; f += stride) {
      xs.push(coord(f, 0, 0)); ys.push(coord(f, 0, 1)); zs.push(coord(f, 0, 2));
    }
    xs.push(pos[0]); ys.push(pos[1]); zs.push(pos[2]);
    return { xs, ys, zs };
  }

  function linkData(t, pos) {
    const xs = [], ys = [], zs = [];
    for (let i = 1; i < A; i++) {
      const j = targetAt(i, t);
      if (j < 0) continue;
      xs.push(pos[i * 3], pos[j * 3], null);
      ys.push(pos[i * 3 + 1], pos[j * 3 + 1], null);
      zs.push(pos[i * 3 + 2], pos[j * 3 + 2], null);
    }
    return { xs, ys, zs };
  }

  // the scene box: the whole run, or a box of fixed size D.window centred on the swarm
  function follow(pos) {
    for (let c = 0; c < 3; c++) {
      let lo = Infinity, hi = -Infinity;
      for (let i = 0; i < A; i++) {
        const v = pos[i * 3 + c];
        if (v < lo) lo = v;
        if (v > hi) hi = v;
      }
      // snapped to a twentieth of the box, so the axes (costly to redraw) move in small steps
      const snap = D.window[c] / 20, half = D.window[c] / 2;
      const mid = Math.round((lo + hi) / 2 / snap) * snap;
      const old = layout.scene[AXES[c]].range;
      if (old[0] !== mid - half) layout.scene[AXES[c]].range = [mid - half, mid + half];
    }
  }
  function wholeRun() {
    for (let c = 0; c < 3; c++) layout.scene[AXES[c]].range = D.range[c].slice();
    const aspect = state.follow ? D.window : D.range.map((r) => r[1] - r[0]);
    const top = Math.max(...aspect);
    layout.scene.aspectratio = { x: aspect[0] / top, y: aspect[1] / top, z: aspect[2] / top };
  }
  const AXES = ["xaxis", "yaxis", "zaxis"];

  function distance(pos, i, j) {
    const dx = pos[i * 3] - pos[j * 3], dy = pos[i * 3 + 1] - pos[j * 3 + 1],
          dz = pos[i * 3 + 2] - pos[j * 3 + 2];
    return Math.sqrt(dx * dx + dy * dy + dz * dz);
  }

  function hoverData(k, t, pos) {
    const out = new Array(A - 1);
    for (let i = 1; i < A; i++) {
      const j = targetAt(i, t);
      out[i - 1] = [j < 0 ? "none" : agentName(j), j < 0 ? "-" : fmt(distance(pos, i, j)),
                    fmt(ratio("distance", k, i)), fmt(ratio("speed", k, i)),
                    fmt(ratio("accel", k, i))];
    }
    return out;
  }

  function followerColors(k) {
    if (state.indicator === "number") {
      return Object.assign({ color: D.shown.slice(1), showscale: D.n > 10,
                             colorbar: { title: { text: "follower" }, len: 0.6 } }, PALETTE);
    }
    const values = new Array(A - 1);
    for (let i = 1; i < A; i++) {
      const v = ratio(state.indicator, k, i);
      values[i - 1] = Number.isFinite(v) ? v : CMIN;
    }
    return { color: values, colorscale: RATIO_SCALE, cmin: CMIN, cmax: CMAX, showscale: true,
             colorbar: { title: { text: INDICATOR_TITLES[state.indicator] }, len: 0.6,
                         tickvals: [CMIN, 0, 0.5, 1, CMAX],
                         ticktext: ["no target", "0", "0.5", "1 (bound)", "\u2265 1.2"] } };
  }

  function refresh(withHover) {
    const started = performance.now();
    const t = state.t;
    const [k] = frameAt(t);
    const pos = positionsAt(t);
    const fx = new Array(A - 1), fy = new Array(A - 1), fz = new Array(A - 1);
    for (let i = 1; i < A; i++) {
      fx[i - 1] = pos[i * 3]; fy[i - 1] = pos[i * 3 + 1]; fz[i - 1] = pos[i * 3 + 2];
    }
    const f = traces[0];
    f.x = fx; f.y = fy; f.z = fz;
    f.marker = Object.assign({ size: markerSize, line: { width: 0 } }, followerColors(k));
    if (withHover || !f.customdata.length) f.customdata = hoverData(k, t, pos);
    Object.assign(traces[1], { x: [pos[0]], y: [pos[1]], z: [pos[2]] });
    const tr = state.trail > 0 ? trailData(t) : { xs: [], ys: [], zs: [], cs: [] };
    Object.assign(traces[2], { x: tr.xs, y: tr.ys, z: tr.zs,
                               line: Object.assign({ width: 2, color: tr.cs }, PALETTE) });
    const lp = leaderPath(t, pos);
    Object.assign(traces[3], { x: lp.xs, y: lp.ys, z: lp.zs });
    const ln = state.links ? linkData(t, pos) : { xs: [], ys: [], zs: [] };
    Object.assign(traces[4], { x: ln.xs, y: ln.ys, z: ln.zs });
    const s = state.selected;
    const sel = s > 0 ? [pos[s * 3], pos[s * 3 + 1], pos[s * 3 + 2]] : null;
    Object.assign(traces[5], sel ? { x: [sel[0]], y: [sel[1]], z: [sel[2]] }
                                 : { x: [], y: [], z: [] });
    if (LABELS) Object.assign(traces[LABEL_TRACE], { x: fx, y: fy, z: fz });
    for (let q = 0; q < 4; q++) {
      const m = traces[SPHERE0 + q];
      if (sel && state.spheres) {
        const r = D.params[s][q];
        m.x = SPHERE.x.map((v) => sel[0] + r * v);
        m.y = SPHERE.y.map((v) => sel[1] + r * v);
        m.z = SPHERE.z.map((v) => sel[2] + r * v);
        m.visible = true;
      } else {
        m.visible = false;
      }
    }
    if (state.follow) follow(pos);
    updateText(k, t, pos);
    series.now(t);
    const prepared = performance.now();
    state.prepMs = prepared - started;
    return Plotly.react(plot, traces, layout, config).then(() => {
      state.drawMs = performance.now() - prepared;
    });
  }

  // ---- text panels ----
  const clock = document.getElementById("clock");
  const slider = document.getElementById("time");
  const status = document.getElementById("status");
  const info = document.getElementById("info");
  function updateText(k, t, pos) {
    clock.textContent = "t = " + t.toFixed(2) + " s / " + tEnd.toFixed(1) + " s";
    if (document.activeElement !== slider) slider.value = String(t);
    const m = D.metrics;
    let html = "<table>";
    const row = (a, b, bad) => "<tr><td>" + a + "</td><td" + (bad ? " class=bad" : "") + ">" +
      b + "</td></tr>";
    html += row("frame", (D.frames[k] + 1) + " / " + D.frames_total);
    if (m) {
      html += row("\u03bb<sub>2</sub>", fmt(m.algebraic_connectivity[k]));
      html += row("components", fmt(m.components[k], 0), m.components[k] > 1);
      html += row("tree depth", fmt(m.tree_depth[k], 0));
      html += row("min distance", fmt(m.min_pair_distance[k]) + " m");
    } else {
      html += row("swarm metrics", "not stored in this run");
    }
    status.innerHTML = html + "</table>";
    const s = state.selected;
    if (s <= 0) return;
    const p = D.params[s];
    const j = targetAt(s, t);
    let h = "<table>";
    h += row("follower", String(D.shown[s]));
    h += row("target", j < 0 ? "none yet" : agentName(j) +
      " (since " + fmt(D.t_select[s], 2) + " s)");
    for (let q = 0; q < PARAM_LABELS.length; q++) h += row(PARAM_LABELS[q], String(p[q]));
    const dr = ratio("distance", k, s), sr = ratio("speed", k, s), ar = ratio("accel", k, s);
    h += row("r", j < 0 ? "-" : fmt(distance(pos, s, j)) + " m");
    h += row("r/\u03c1", fmt(dr), dr > 1);
    h += row("|u|/U<sub>L</sub>", fmt(sr), sr > 1);
    h += row("|du/dt|/A", fmt(ar), ar > 1);
    info.innerHTML = h + "</table>";
  }

  // ---- the colour legend and the time-series panel (viewer_parts.js) ----
  const panels = window.swarmParts.panels({ D, F, A, ratio, t0, tEnd, GRAY, RED, VIRIDIS,
                                      INDICATOR_TITLES, SPHERE_NAMES, SPHERE_COLORS,
                                      setTime: (t) => setTime(t) });
  const series = panels.series;
  function legend() { panels.legend(state.indicator); }

  // ---- controls ----
  const plot = document.getElementById("plot");
  const config = { displaylogo: false, responsive: true, scrollZoom: true };
  const playButton = document.getElementById("play");
  let dirty = true, hoverDirty = true, busy = false, last = null;
  let fpsCount = 0, fpsSince = performance.now();

  function setPlaying(on) {
    state.playing = on;
    if (on && state.t >= tEnd) state.t = t0;
    playButton.textContent = on ? "Pause" : "Play";
    dirty = true; hoverDirty = true;
    if (!on) shareTime(true);
  }
  function setTime(t) {
    state.t = Math.min(Math.max(t, t0), tEnd);
    dirty = true; hoverDirty = true;
    shareTime(true);
  }
  // the current time in the page's address (#t=SECONDS), so a moment can be shared
  let sharedAt = 0;
  function shareTime(now) {
    const wall = performance.now();
    if (!now && wall - sharedAt < 1000) return;
    sharedAt = wall;
    history.replaceState(null, "", "#t=" + state.t.toFixed(2));
  }
  function addressTime() {
    const m = /(?:^#|&)t=([0-9.eE+-]+)/.exec(location.hash);
    const t = m ? parseFloat(m[1]) : NaN;
    return Number.isFinite(t) ? t : null;
  }
  function select(i) {
    state.selected = i > 0 && i < A ? i : -1;
    document.getElementById("follower").value = state.selected > 0 ? D.shown[state.selected] : "";
    if (state.selected <= 0) {
      info.textContent = "Click a follower (or type its number) to show its spheres and values.";
    }
    series.follower(state.selected);
    dirty = true;
  }

  slider.min = String(t0); slider.max = String(tEnd);
  slider.step = String((tEnd - t0) / 2000 || 1);
  playButton.addEventListener("click", () => setPlaying(!state.playing));
  slider.addEventListener("input", () => setTime(parseFloat(slider.value)));
  speedSelect.addEventListener("change", () => { state.speed = parseFloat(speedSelect.value); });
  document.getElementById("indicator").addEventListener("change", (e) => {
    state.indicator = e.target.value; dirty = true; legend();
  });
  document.getElementById("trail").addEventListener("change", (e) => {
    state.trail = parseFloat(e.target.value); dirty = true;
  });
  document.getElementById("links").addEventListener("change", (e) => {
    state.links = e.target.checked; dirty = true;
  });
  document.getElementById("follow").addEventListener("change", (e) => {
    state.follow = e.target.checked; wholeRun(); dirty = true;
  });
  document.getElementById("spheres").addEventListener("change", (e) => {
    state.spheres = e.target.checked; dirty = true;
  });
  document.getElementById("follower").addEventListener("change", (e) => {
    const wanted = parseInt(e.target.value, 10);
    const i = D.shown.indexOf(wanted);
    if (i > 0) select(i);
    else { select(-1); info.textContent = "Follower " + e.target.value + " is not shown."; }
  });
  document.addEventListener("keydown", (e) => {
    if (e.target.tagName === "INPUT" && e.target.type === "number") return;
    if (e.code === "Space") { e.preventDefault(); setPlaying(!state.playing); }
  });

  function tick(now) {
    if (state.playing && last !== null) {
      state.t += (now - last) / 1000 * state.speed;
      if (state.t >= tEnd) { state.t = tEnd; setPlaying(false); }
      dirty = true;
      shareTime(false);
    }
    last = now;
    if (dirty && !busy) {
      busy = true; dirty = false;
      const withHover = hoverDirty && !state.playing || A <= 1000;
      if (withHover) hoverDirty = false;
      refresh(withHover).then(() => {
        busy = false; state.draws++; fpsCount++;
        document.body.dataset.draws = String(state.draws);
      });
    }
    if (now - fpsSince > 1000) {
      state.fps = fpsCount * 1000 / (now - fpsSince); fpsCount = 0; fpsSince = now;
    }
    requestAnimationFrame(tick);
  }

  document.getElementById("note").textContent = D.note;
  const marks = document.getElementById("manoeuvres");
  for (const [t] of D.manoeuvres) {
    const o = document.createElement("option");
    o.value = String(t);
    marks.appendChild(o);
  }
  const opening = addressTime();
  state.t = Math.min(Math.max(opening === null ? D.opening_time : opening, t0), tEnd);
  legend();
  wholeRun();
  await series.draw();
  refresh(true).then(() => {
    plot.on("plotly_click", (ev) => {
      const pt = ev.points && ev.points[0];
      if (pt && pt.curveNumber === 0) select(pt.pointNumber + 1);
    });
    state.draws++;
    document.body.dataset.draws = String(state.draws);
    document.body.dataset.ready = "1";
    requestAnimationFrame(tick);
  });

  window.swarmViewer = { state, layout, setTime, setPlaying, select, frameAt, series };
})();
