// An airframe's similarity chart (uPlot, static/vendor/uplot): per axis the similarity of each flight
// shown, a point per flight coloured by its verdict (click it to open the flight), the thresholds
// dashed, each baseline as a dotted vertical line, each maintenance event as a purple one.
// Data: the figure's data-chart (app.web.chart.chart_data).
(function () {
  "use strict";
  var figure = document.getElementById("history-chart");
  if (!figure || !window.uPlot) return;
  var chart = JSON.parse(figure.getAttribute("data-chart"));
  var flights = chart.flights;
  if (!flights.length) return;
  var AXES = ["x", "y", "z"];
  var AXIS = {x: "#c2410c", y: "#15803d", z: "#1d4ed8"};
  var DASH = {x: [7, 4], y: [2, 4], z: [12, 4, 2, 4]};
  var VERDICT = {healthy: "#1b7a36", suspect: "#d97706", fault: "#b3141b", unknown: "#6b7280"};

  var data = [flights.map(function (_, i) { return i; })];
  var series = [{label: "flight", value: function (u, i) { return i == null || !flights[i] ? "" : flights[i].file; }}];
  AXES.forEach(function (a) {
    data.push(flights.map(function (f) { return f[a]; }));
    series.push({label: a, stroke: AXIS[a], width: 2, points: {show: false}});
  });
  AXES.forEach(function (a) {
    data.push(flights.map(function (f) { return f[a + "_threshold"]; }));
    series.push({label: a + " threshold", stroke: AXIS[a], width: 1.25, dash: DASH[a], points: {show: false}});
  });

  // the band that matters, not 0-1: every similarity and threshold shown, with a little room
  var values = [];
  data.slice(1).forEach(function (column) { column.forEach(function (v) { if (v != null) values.push(v); }); });
  var low = Math.max(0, Math.min.apply(null, values) - 0.05), high = Math.min(1, Math.max.apply(null, values) + 0.05);

  function drawPoints(u) {
    var ctx = u.ctx, r = 5 * devicePixelRatio;
    ctx.save();
    AXES.forEach(function (a, k) {
      flights.forEach(function (f, i) {
        if (f[a] == null) return;
        var x = u.valToPos(i, "x", true), y = u.valToPos(f[a], "y", true);
        ctx.beginPath();
        if (k === 0) ctx.arc(x, y, r, 0, 2 * Math.PI);  // a shape per axis: the axes differ without colour
        else if (k === 1) ctx.rect(x - r, y - r, 2 * r, 2 * r);
        else { ctx.moveTo(x, y - 1.2 * r); ctx.lineTo(x + r, y + r); ctx.lineTo(x - r, y + r); ctx.closePath(); }
        ctx.fillStyle = VERDICT[f.verdict] || VERDICT.unknown;
        ctx.strokeStyle = AXIS[a];
        ctx.lineWidth = 1.5 * devicePixelRatio;
        ctx.fill();
        ctx.stroke();
      });
    });
    ctx.font = 11 * devicePixelRatio + "px system-ui, sans-serif";
    chart.baselines.forEach(function (b, n) {
      var x = u.valToPos(b.at, "x", true);
      if (x < u.bbox.left || x > u.bbox.left + u.bbox.width) return;
      ctx.strokeStyle = "#374151";
      ctx.setLineDash([3 * devicePixelRatio, 3 * devicePixelRatio]);
      ctx.beginPath();
      ctx.moveTo(x, u.bbox.top);
      ctx.lineTo(x, u.bbox.top + u.bbox.height);
      ctx.stroke();
      ctx.setLineDash([]);
      // labels take turns on two rows above the data, inside the plot whichever side they fall
      var width = ctx.measureText(b.label).width, pad = 4 * devicePixelRatio;
      var left = x + pad + width > u.bbox.left + u.bbox.width ? x - pad - width : x + pad;
      var top = u.bbox.top + (n % 2 ? 26 : 12) * devicePixelRatio;
      ctx.fillStyle = "rgba(255,255,255,0.85)";
      ctx.fillRect(left - 2, top - 11 * devicePixelRatio, width + 4, 14 * devicePixelRatio);
      ctx.fillStyle = "#111827";
      ctx.fillText(b.label, left, top);
    });
    (chart.events || []).forEach(function (e) {
      var x = u.valToPos(e.at, "x", true);
      if (x < u.bbox.left || x > u.bbox.left + u.bbox.width) return;
      ctx.strokeStyle = "#7c3aed";
      ctx.lineWidth = 2 * devicePixelRatio;
      ctx.beginPath();
      ctx.moveTo(x, u.bbox.top);
      ctx.lineTo(x, u.bbox.top + u.bbox.height);
      ctx.stroke();
      var label = e.label, width = ctx.measureText(label).width, pad = 4 * devicePixelRatio;
      var left = x + pad + width > u.bbox.left + u.bbox.width ? x - pad - width : x + pad;
      var top = u.bbox.top + u.bbox.height - 6 * devicePixelRatio;
      ctx.fillStyle = "rgba(255,255,255,0.85)";
      ctx.fillRect(left - 2, top - 11 * devicePixelRatio, width + 4, 14 * devicePixelRatio);
      ctx.fillStyle = "#5b21b6";
      ctx.fillText(label, left, top);
    });
    ctx.restore();
  }

  function size() {
    var wide = figure.clientWidth || 320;
    return {width: Math.max(240, wide - 16), height: wide < 500 ? 240 : 300};
  }

  var holder = figure.querySelector(".plot-area");
  var u = new uPlot(Object.assign({
    series: series,
    scales: {x: {time: false, range: [-0.5, flights.length - 0.5]}, y: {range: [low, high]}},
    axes: [
      {incrs: [1, 2, 5, 10, 20, 50, 100], values: function (self, splits) {
        return splits.map(function (i) { return Number.isInteger(i) && flights[i] ? flights[i].when.slice(0, 10) : ""; });
      }},
      {label: "similarity", size: 56, values: function (self, splits) { return splits.map(function (v) { return v.toFixed(2); }); }}
    ],
    cursor: {points: {show: false}},
    hooks: {draw: [drawPoints]}
  }, size()), data, holder);

  u.over.addEventListener("click", function () {
    var i = u.cursor.idx;
    if (i != null && flights[i] && u.select.width === 0) window.location.href = flights[i].href;
  });
  u.over.style.cursor = "pointer";
  figure.setAttribute("data-drawn", "true");

  var resizing = null;
  window.addEventListener("resize", function () {
    clearTimeout(resizing);
    resizing = setTimeout(function () { u.setSize(size()); }, 150);
  });
})();
