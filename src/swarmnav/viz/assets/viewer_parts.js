// swarmnav viewer: the parts that stand alone. A unit sphere for mesh3d, and the colour legend
// and the panel of time series synced to the slider. The page loads this before viewer.js,
// which calls swarmParts.panels() with what the panels need.
window.swarmParts = {};

window.swarmParts.sphere = function () {
  "use strict";
  const nLat = 12, nLon = 24, x = [], y = [], z = [], I = [], J = [], K = [];
  for (let a = 0; a <= nLat; a++) {
    const th = Math.PI * a / nLat;
    for (let b = 0; b < nLon; b++) {
      const ph = 2 * Math.PI * b / nLon;
      x.push(Math.sin(th) * Math.cos(ph)); y.push(Math.sin(th) * Math.sin(ph));
      z.push(Math.cos(th));
    }
  }
  for (let a = 0; a < nLat; a++) {
    for (let b = 0; b < nLon; b++) {
      const p = a * nLon + b, q = a * nLon + (b + 1) % nLon;
      I.push(p, q); J.push(p + nLon, p + nLon); K.push(q, q + nLon);
    }
  }
  return { x, y, z, i: I, j: J, k: K };
};

window.swarmParts.panels = function (ctx) {
  "use strict";
  const { D, F, A, ratio, t0, tEnd, GRAY, RED, VIRIDIS, INDICATOR_TITLES, SPHERE_NAMES,
          SPHERE_COLORS, setTime } = ctx;

  // ---- colour legend ----
  function legend(indicator) {
    const dot = (c, ring) => "<span class=swatch style='background:" + c +
      (ring ? ";border:2px solid " + ring + ";background:none" : "") + "'></span>";
    const rows = [];
    if (indicator === "number") {
      rows.push([dot(D.palette.colorscale[0][1]), "each follower in its figures' colour " +
        "(by number)"]);
    } else {
      const name = INDICATOR_TITLES[indicator];
      rows.push([dot(GRAY), "no target yet (resting)"]);
      rows.push([dot(VIRIDIS[0]), name + " = 0"], [dot(VIRIDIS[2]), name + " = 0.5"]);
      rows.push([dot(VIRIDIS[4]), name + " = 1, the bound"], [dot(RED), "beyond the bound"]);
    }
    rows.push([dot("black"), "the leader (diamond) and its path"]);
    rows.push([dot("#7f7f7f"), "target links, follower to target"]);
    rows.push([dot("#fff", "#d62728"), "the selected follower"]);
    SPHERE_NAMES.forEach((n, q) => rows.push([dot(SPHERE_COLORS[q]), "sphere " + n]));
    document.getElementById("legend").innerHTML = "<table>" +
      rows.map(([a, b]) => "<tr><td>" + a + "</td><td>" + b + "</td></tr>").join("") +
      "</table>";
  }

  // ---- time series panel, synced to the slider ----
  const series = (function () {
    const div = document.getElementById("series");
    const times = D.times;
    const NAMES = [["distance", "r/\u03c1"], ["speed", "|u|/U<sub>L</sub>"],
                   ["accel", "|du/dt|/A"]];
    function column(name, i) {
      const out = new Array(F);
      for (let k = 0; k < F; k++) {
        if (i > 0) { const v = ratio(name, k, i); out[k] = Number.isFinite(v) ? v : null; }
        else {
          let top = -Infinity;
          for (let j = 1; j < A; j++) { const v = ratio(name, k, j); if (v > top) top = v; }
          out[k] = Number.isFinite(top) ? top : null;
        }
      }
      return out;
    }
    const maxima = NAMES.map(([name]) => column(name, 0));
    const m = D.metrics;
    const traces = NAMES.map(([, label], q) => ({
      type: "scatter", mode: "lines", x: times, y: maxima[q], name: label + " (max)",
      line: { width: 1.3, color: ["#1f77b4", "#ff7f0e", "#2ca02c"][q] },
      hovertemplate: label + " = %{y:.3f} at %{x:.1f} s<extra></extra>" }));
    if (m) {
      traces.push({ type: "scatter", mode: "lines", x: times, y: m.min_pair_distance,
                    name: "min distance [m]", yaxis: "y2", line: { width: 1.2, color: "#555" },
                    connectgaps: true,
                    hovertemplate: "min distance %{y:.3f} m<extra></extra>" });
      traces.push({ type: "scatter", mode: "lines", x: times, y: m.components,
                    name: "components", yaxis: "y3", connectgaps: true,
                    line: { width: 1.2, color: "#d62728",
                    shape: "hv" }, hovertemplate: "%{y} components<extra></extra>" });
    }
    const shapes = D.manoeuvres.map(([t]) => ({ type: "line", x0: t, x1: t, yref: "paper",
      y0: 0, y1: 1, line: { width: 1, dash: "dot", color: "#888" } }));
    const annotations = D.manoeuvres.map(([t, label]) => ({ x: t, y: 1, yref: "paper",
      text: label, showarrow: false, xanchor: "left", yanchor: "top",
      font: { size: 9, color: "#555" } }));
    const NOW = shapes.length;
    shapes.push({ type: "line", x0: t0, x1: t0, yref: "paper", y0: 0, y1: 1,
                  line: { width: 2, color: "#d62728" } });
    const layout = {
      margin: { l: 48, r: 48, t: 24, b: 30 }, showlegend: true,
      legend: { orientation: "h", x: 0, y: 1.0, yanchor: "bottom", font: { size: 10 } },
      xaxis: { range: [t0, tEnd], anchor: m ? "y2" : "y",
               title: { text: "t [s]", standoff: 2 } },
      yaxis: { domain: m ? [0.45, 1] : [0, 1], title: { text: "ratio", font: { size: 10 } },
               rangemode: "tozero" },
      yaxis2: { domain: [0, 0.33], title: { text: "[m]", font: { size: 10 } },
                rangemode: "tozero" },
      yaxis3: { overlaying: "y2", side: "right", rangemode: "tozero", dtick: 1,
                title: { text: "comp.", font: { size: 10 } } },
      shapes, annotations, uirevision: "keep",
    };
    let pending = null;
    return {
      draw() {
        return Plotly.newPlot(div, traces, layout, { displaylogo: false, responsive: true,
                                                     displayModeBar: false }).then(() => {
          div.on("plotly_click", (ev) => { if (ev.points[0]) setTime(ev.points[0].x); });
        });
      },
      follower(i) {
        NAMES.forEach(([name, label], q) => {
          traces[q].y = i > 0 ? column(name, i) : maxima[q];
          traces[q].name = label + (i > 0 ? " (follower " + D.shown[i] + ")" : " (max)");
        });
        Plotly.react(div, traces, layout);
      },
      now(t) {
        const line = layout.shapes[NOW];
        if (line.x0 === t) return;
        line.x0 = t; line.x1 = t;
        if (pending === null) {
          pending = requestAnimationFrame(() => {
            pending = null;
            Plotly.relayout(div, { ["shapes[" + NOW + "].x0"]: line.x0,
                                   ["shapes[" + NOW + "].x1"]: line.x1 });
          });
        }
      },
      get time() { return layout.shapes[NOW].x0; },
    };
  })();

  return { legend, series };
};
