// The flight page's plots, drawn with uPlot (static/vendor/uplot, served by the app): the accelerometer
// with the steady stretches shaded, its vibration spectrum beside the baseline's, a spectrogram of the
// whole flight, VIBE and clipping, motor outputs, altitude and the flight modes; parameters and the
// autopilot's messages on demand. Data: GET /api/v1/logs/{id}/plots.
(function () {
  "use strict";
  var section = document.getElementById("plots");
  if (!section || !window.uPlot) return;
  var AXIS = {x: "#c2410c", y: "#15803d", z: "#1d4ed8"};
  var MOTOR = ["#1d4ed8", "#c2410c", "#15803d", "#7c3aed", "#b45309", "#0e7490", "#be185d", "#4b5563"];
  var MODE = ["#dbeafe", "#dcfce7", "#fef3c7", "#fae8ff", "#e0f2fe", "#fee2e2", "#ede9fe", "#f1f5f9"];
  var windows = JSON.parse(section.getAttribute("data-windows") || "[]");
  var charts = [];

  function getJSON(url) {
    return fetch(url, {credentials: "same-origin", headers: {Accept: "application/json"}})
      .then(function (r) { return r.ok ? r.json() : null; })
      .catch(function () { return null; });
  }

  function size(figure) {
    var wide = figure.clientWidth || section.clientWidth || 320;
    return {width: Math.max(240, wide - 16), height: wide < 500 ? 200 : 250};
  }

  function shadeSteady(u) {
    var ctx = u.ctx;
    ctx.save();
    ctx.fillStyle = "rgba(27, 122, 54, 0.12)";
    windows.forEach(function (w) {
      var left = u.valToPos(w[0], "x", true), right = u.valToPos(w[1], "x", true);
      ctx.fillRect(left, u.bbox.top, Math.max(1, right - left), u.bbox.height);
    });
    ctx.restore();
  }

  // channels: [[name, {t, min, max?}, colour]]; every channel of one chart shares its time base
  function envelopeData(channels) {
    var data = [channels[0][1].t], series = [{label: "time (s)"}], bands = [];
    channels.forEach(function (c) {
      data.push(c[1].min);
      series.push({label: c[0], stroke: c[2], width: 1});
      if (c[1].max) {
        data.push(c[1].max);
        series.push({label: c[0] + " (max)", stroke: c[2], width: 1});
        bands.push({series: [series.length - 1, series.length - 2], fill: c[2] + "33"});
      }
    });
    return {data: data, series: series, bands: bands};
  }

  function draw(figure, made, unit, shaded, extra) {
    figure.hidden = false;
    var holder = figure.querySelector(".plot-area");
    var options = Object.assign({
      series: made.series, bands: made.bands, cursor: {sync: {key: "flight"}},
      scales: {x: {time: false}}, axes: [{label: "s"}, {label: unit, size: 56}],
      legend: {live: false}, hooks: shaded ? {drawClear: [shadeSteady]} : {}
    }, size(figure), extra || {});
    charts.push([figure, new uPlot(options, made.data, holder)]);
  }

  function modeStrip(modes, duration) {
    var strip = document.getElementById("mode-strip");
    if (!strip || !modes.length || !(duration > 0)) return;
    var names = [];
    modes.forEach(function (m) {
      if (names.indexOf(m[2]) < 0) names.push(m[2]);
      var part = document.createElement("span");
      part.className = "mode";
      part.style.flexGrow = String(Math.max(m[1] - m[0], 0.001));
      part.style.background = MODE[names.indexOf(m[2]) % MODE.length];
      part.title = m[2] + ": " + m[0].toFixed(0) + "-" + m[1].toFixed(0) + " s";
      part.textContent = (m[1] - m[0]) / duration > 0.08 ? m[2] : "";
      strip.appendChild(part);
    });
    strip.hidden = false;
  }

  // a spectrum's dB at frequency f, linearly between its bins (null outside them)
  function at(spectrum, axis, f) {
    var fs = spectrum.f, i = 1;
    if (f < fs[0] || f > fs[fs.length - 1]) return null;
    while (i < fs.length - 1 && fs[i] < f) i++;
    var w = fs[i] === fs[i - 1] ? 0 : (f - fs[i - 1]) / (fs[i] - fs[i - 1]);
    return spectrum[axis][i - 1] + w * (spectrum[axis][i] - spectrum[axis][i - 1]);
  }

  function meanSpectrum(own, others) {
    // the baseline flights' spectra on this flight's bins, averaged as power (not as dB)
    var same = others.filter(function (s) { return s && Math.abs(s.rate_hz - own.rate_hz) < 0.02 * own.rate_hz; });
    if (!same.length) return null;
    var out = {};
    ["x", "y", "z"].forEach(function (axis) {
      out[axis] = own.f.map(function (f) {
        var sum = 0, n = 0;
        same.forEach(function (s) {
          var db = at(s, axis, f);
          if (db !== null) { sum += Math.pow(10, db / 10); n++; }
        });
        return n ? Math.round(100 * Math.log10(sum / n)) / 10 : null;
      });
    });
    return out;
  }

  function spectrumChart(own, reference) {
    var figure = document.getElementById("plot-spectrum");
    var data = [own.f], series = [{label: "Hz"}];
    ["x", "y", "z"].forEach(function (axis) {
      data.push(own[axis]);
      series.push({label: axis + " this flight", stroke: AXIS[axis], width: 1.5});
    });
    if (reference) {
      ["x", "y", "z"].forEach(function (axis) {
        data.push(reference[axis]);
        series.push({label: axis + " baseline", stroke: AXIS[axis], width: 1, dash: [5, 4]});
      });
    }
    figure.querySelector(".note").textContent = own.segments + " steady segments of " + own.name + " at " +
      Math.round(own.rate_hz) + " Hz" + (reference ? "; dashed: the baseline's flights" : "");
    draw(figure, {data: data, series: series, bands: []}, "dB", false,
         {axes: [{label: "Hz"}, {label: "dB", size: 56}], cursor: {}});
  }

  // dark blue (quiet) through teal to yellow (strong), 5 stops
  var HEAT = [[13, 8, 135], [84, 2, 163], [33, 145, 140], [122, 209, 81], [253, 231, 37]];
  function heat(v) {
    var x = Math.min(Math.max(v, 0), 1) * (HEAT.length - 1), i = Math.min(Math.floor(x), HEAT.length - 2);
    var a = HEAT[i], b = HEAT[i + 1], w = x - i;
    return "rgb(" + [0, 1, 2].map(function (k) { return Math.round(a[k] + w * (b[k] - a[k])); }).join(",") + ")";
  }

  function quantile(values, q) {
    var sorted = values.slice().sort(function (a, b) { return a - b; });
    return sorted[Math.min(sorted.length - 1, Math.floor(q * sorted.length))];
  }

  // time along x (zooms with the other plots), frequency up, colour the power of the three axes together
  function spectrogramChart(sg) {
    var figure = document.getElementById("plot-spectrogram");
    var flat = [].concat.apply([], sg.db);
    var low = quantile(flat, 0.05), high = quantile(flat, 0.995);
    var half = sg.window_s / 2, df = sg.f.length > 1 ? sg.f[1] - sg.f[0] : 1;
    var top = sg.f[sg.f.length - 1] + df / 2;
    function paint(u) {
      var ctx = u.ctx, shown = u.scales.x;
      ctx.save();
      ctx.beginPath();
      ctx.rect(u.bbox.left, u.bbox.top, u.bbox.width, u.bbox.height);
      ctx.clip();
      sg.t.forEach(function (t, i) {
        if (t + half < shown.min || t - half > shown.max) return;
        var left = u.valToPos(t - half, "x", true), right = u.valToPos(t + half, "x", true);
        sg.f.forEach(function (f, j) {
          var y0 = u.valToPos(f + df / 2, "y", true), y1 = u.valToPos(f - df / 2, "y", true);
          ctx.fillStyle = heat((sg.db[i][j] - low) / Math.max(high - low, 1));
          ctx.fillRect(left, y0, Math.max(1, right - left + 0.5), Math.max(1, y1 - y0 + 0.5));
        });
      });
      ctx.restore();
    }
    figure.querySelector(".note").textContent = sg.name + " at " + Math.round(sg.rate_hz) + " Hz, windows of " +
      sg.window_s.toFixed(2) + " s; colour from " + low + " dB (dark) to " + high + " dB (yellow)";
    draw(figure, {data: [sg.t, sg.t.map(function () { return null; })],
                  series: [{label: "time (s)"}, {label: "Hz", show: false}], bands: []}, "Hz", false,
         {scales: {x: {time: false}, y: {auto: false, range: [0, top]}}, hooks: {draw: [paint]},
          axes: [{label: "s"}, {label: "Hz", size: 56}], legend: {show: false}});
  }

  // a folded table filled the first time it is opened: a log holds hundreds of parameters
  function lazyTable(id, rows, total) {
    var details = document.getElementById(id);
    if (!details || !rows.length) return;
    details.hidden = false;
    details.querySelector(".count").textContent = total > rows.length ? rows.length + " of " + total : rows.length;
    details.addEventListener("toggle", function () {
      var body = details.querySelector("tbody");
      if (!details.open || body.childElementCount) return;
      rows.forEach(function (cells) {
        var row = document.createElement("tr");
        cells.forEach(function (cell) {
          var td = document.createElement("td");
          td.textContent = cell === null ? "–" : String(cell);
          row.appendChild(td);
        });
        body.appendChild(row);
      });
    });
  }

  var baselineUrls = (section.getAttribute("data-baseline-plots") || "").split(" ").filter(Boolean);
  Promise.all([getJSON(section.getAttribute("data-plots"))].concat(baselineUrls.map(getJSON)))
    .then(function (all) {
      var plots = all[0];
      var status = document.getElementById("plots-status");
      if (!plots) {
        status.textContent = "No plots for this flight yet: they are made when a worker next reads its log.";
        return;
      }
      status.hidden = true;
      modeStrip(plots.modes, plots.duration_s);
      if (plots.accel) {
        var a = plots.accel;
        document.querySelector("#plot-accel .note").textContent = a.name + " at " + Math.round(a.rate_hz) +
          " Hz, each axis about its median (gravity left out)";
        draw(document.getElementById("plot-accel"), envelopeData(["x", "y", "z"].map(function (axis) {
          return [axis, a[axis], AXIS[axis]];
        })), "m/s²", true);
      }
      if (plots.spectrum) {
        spectrumChart(plots.spectrum, meanSpectrum(plots.spectrum, all.slice(1).map(function (p) {
          return p && p.spectrum;
        })));
      }
      if (plots.spectrogram) spectrogramChart(plots.spectrogram);
      if (plots.vibe) {
        var v = plots.vibe;
        var made = envelopeData(["x", "y", "z"].filter(function (k) { return v[k]; }).map(function (k) {
          return [k, v[k], AXIS[k]];
        }));
        if (v.clip) {
          made.data.push(v.clip.max || v.clip.min);
          made.series.push({label: "clipping (count)", stroke: "#b3141b", width: 1, dash: [2, 3], scale: "clip"});
        }
        draw(document.getElementById("plot-vibe"), made, "m/s²", true,
             {axes: [{label: "s"}, {label: "m/s²", size: 56}, {scale: "clip", side: 1, grid: {show: false}}]});
      }
      if (plots.motors) {
        var m = plots.motors;
        draw(document.getElementById("plot-motors"), envelopeData(m.channels.filter(function (c) { return m[c]; })
          .map(function (c, i) { return [c, m[c], MOTOR[i % MOTOR.length]]; })), m.unit, true);
      }
      if (plots.altitude) {
        draw(document.getElementById("plot-altitude"), envelopeData([["altitude", plots.altitude, "#374151"]]), "m", true);
      }
      var params = plots.params || {};
      lazyTable("params", Object.keys(params).map(function (name) { return [name, params[name]]; }));
      var messages = plots.messages;
      if (messages) lazyTable("messages", messages.rows, messages.total);
    });

  var resizing = null;
  window.addEventListener("resize", function () {
    clearTimeout(resizing);
    resizing = setTimeout(function () {
      charts.forEach(function (pair) { pair[1].setSize(size(pair[0])); });
    }, 150);
  });
})();
