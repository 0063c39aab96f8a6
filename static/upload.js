// The upload page with JavaScript: each chosen file goes to POST /api/v1/logs on its own request, with
// a progress bar fed by XHR upload events, then its status is polled until the analysis is done.
// Without JavaScript the same form posts to /upload. File names are only ever set as text.
(function () {
  "use strict";
  var POLL_MS = 1000;
  var form = document.getElementById("upload-form");
  var list = document.getElementById("upload-list");
  if (!form || !list || !window.FormData || !window.XMLHttpRequest) return;
  var api = form.getAttribute("data-api");
  var csrf = form.querySelector("input[name=csrf_token]").value;
  var picker = form.querySelector("input[type=file]");

  function el(tag, cls, text) {
    var node = document.createElement(tag);
    if (cls) node.className = cls;
    if (text !== undefined) node.textContent = text;
    return node;
  }

  function Row(file) {
    this.item = el("li", "upload");
    this.item.setAttribute("data-file", file.name);
    this.bar = el("progress");
    this.bar.max = 100;
    this.bar.value = 0;
    this.pct = el("span", "pct", "0 %");
    this.state = el("span", "state", "uploading…");
    this.item.append(el("span", "name", file.name), this.bar, this.pct, this.state);
    list.append(this.item);
  }
  Row.prototype.progress = function (percent) {
    var value = Math.max(0, Math.min(100, Math.round(percent)));
    this.bar.value = value;
    this.pct.textContent = value + " %";
  };
  Row.prototype.show = function (text, link) {
    this.state.textContent = text;
    if (link) {
      var a = el("a", "result", "open the result");
      a.href = link;
      this.state.append(" · ", a);
    }
  };
  Row.prototype.fail = function (text) {
    this.item.classList.add("error");
    this.item.setAttribute("data-state", "error");
    this.state.textContent = "refused: " + text;
  };

  // what the verdict asks of the crew, as the flight page says it
  var VERDICT_WORDS = {
    healthy: "healthy, no sign of propeller damage",
    suspect: "suspect, inspect the propellers before the next flight",
    fault: "fault, do not fly until the propellers are checked",
    unknown: "no verdict (the flight page says what is missing)"
  };

  function parse(text) {
    try { return JSON.parse(text); } catch (e) { return {}; }
  }

  function poll(row, id, link) {
    fetch(api + "/" + encodeURIComponent(id), {headers: {Accept: "application/json"}, credentials: "same-origin"})
      .then(function (r) { return r.json().then(function (body) { return [r, body]; }); })
      .then(function (pair) {
        var r = pair[0], body = pair[1];
        if (!r.ok) { row.fail(body.detail || "HTTP " + r.status); return; }
        row.item.setAttribute("data-state", body.status);
        if (body.status === "failed") { row.fail(body.error || "the analysis failed"); return; }
        var verdict = body.status === "done" && body.analysis ? body.analysis.verdict : null;
        if (verdict) row.item.setAttribute("data-verdict", verdict);
        row.show(verdict ? "analysed: " + (VERDICT_WORDS[verdict] || verdict) : body.status + "…", body.url || link);
        if (body.status !== "done") setTimeout(function () { poll(row, id, link); }, POLL_MS);
      })
      .catch(function () { setTimeout(function () { poll(row, id, link); }, POLL_MS * 5); });
  }

  function send(file, airframe) {
    var row = new Row(file);
    var data = new FormData();
    data.append("file", file, file.name);
    if (airframe) data.append("airframe", airframe);
    var xhr = new XMLHttpRequest();
    xhr.open("POST", api);
    xhr.setRequestHeader("X-CSRF-Token", csrf);
    xhr.setRequestHeader("Accept", "application/json");
    xhr.upload.addEventListener("progress", function (e) {
      if (e.lengthComputable) row.progress(100 * e.loaded / e.total);
    });
    xhr.upload.addEventListener("load", function () { row.progress(100); });
    xhr.addEventListener("load", function () {
      var body = parse(xhr.responseText);
      if (xhr.status === 200 || xhr.status === 202) {
        row.progress(100);
        var link = body.url || "/flights/" + body.id;
        row.item.setAttribute("data-log-id", body.id);
        row.show(xhr.status === 200 ? "uploaded before · " + body.status : body.status, link);
        poll(row, body.id, link);
      } else {
        row.fail(body.detail || "HTTP " + xhr.status);
      }
    });
    xhr.addEventListener("error", function () { row.fail("the upload did not reach the server"); });
    xhr.send(data);
  }

  form.addEventListener("submit", function (event) {
    if (!picker.files.length) return;
    event.preventDefault();
    var airframe = form.querySelector("input[name=airframe]").value.trim();
    Array.prototype.forEach.call(picker.files, function (file) { send(file, airframe); });
    form.reset();
  });
})();
