// One trial: play once, no seeking or replay, answer only after the clip has ended.
// The server enforces the same rules; this keeps an honest participant on the path and records how the clip played:
// stalls, time hidden, pauses, rate changes and seek attempts, which the export sums per trial.
(function () {
  "use strict";
  // The token and the wait come as JSON, the URLs as data attributes rendered from the route names.
  var config = JSON.parse(document.getElementById("trial-config").textContent);
  var video = document.getElementById("clip");
  var play = document.getElementById("play");
  var status = document.getElementById("status");
  var form = document.getElementById("answer");
  var choices = document.getElementById("choices");
  var radios = form.querySelectorAll("input[name=choice]");
  var next = document.getElementById("continue");
  var events = [];  // logged, not yet in a batch
  var pending = [];  // batches sent or to send, kept until the server acknowledges them (it stores each once)
  var watched = 0;
  var open = false;  // the choices may be used
  var playing = false;  // between Play and the clip's end: leaving warns
  var stalledSince = null;
  var unseenSince = null;  // since when the playing clip has been out of sight: page hidden or covered by a prompt
  var unseenCause = "";
  var unseenMs = 0;  // in all, this clip
  var toldMs = 0;  // how much of it the participant has been told
  var notice = document.getElementById("notice");

  function log(type, extra) {
    var event = {type: type, t: Date.now()};
    if (video) { event.at = Math.round(video.currentTime * 1000) / 1000; }
    for (var key in extra || {}) { event[key] = extra[key]; }
    events.push(event);
  }

  function post(url, body) {
    body.token = config.token;
    return fetch(url, {method: "POST", headers: {"Content-Type": "application/json"},
                       body: JSON.stringify(body), credentials: "omit", cache: "no-store"});
  }

  function batchId() {
    var bytes = new Uint8Array(12);
    (window.crypto || window.msCrypto).getRandomValues(bytes);
    return Array.prototype.map.call(bytes, function (b) { return ("0" + b.toString(16)).slice(-2); }).join("");
  }

  // The events logged so far become a batch with an id of its own; every batch not yet acknowledged is sent.
  function batches() {
    if (events.length) { pending.push({id: batchId(), events: events.splice(0, events.length)}); }
    return pending.slice();
  }

  function acknowledged(ids) {
    pending = pending.filter(function (batch) { return (ids || []).indexOf(batch.id) < 0; });
  }

  var answered = false;
  // The clip's end, with the events so far: retried until acknowledged (a lost request or a busy server loses
  // nothing), and anything still unacknowledged goes again with the answer.
  function sendEvents(ended, delay) {
    if (answered) { return; }
    post(video.dataset.events, {batches: batches(), ended: ended}).then(function (response) {
      if (response.ok) { return response.json().then(function (data) { acknowledged(data.stored); }); }
      if (response.status >= 500 || response.status === 429) { throw new Error("busy"); }
      // Refused for good (answered already, too many): the answer carries what is left.
    }).catch(function () {
      setTimeout(function () { sendEvents(ended, Math.min(2 * delay, 30000)); }, delay);
    });
  }

  function show(id, visible) { var el = document.getElementById(id); if (el) { el.hidden = !visible; } }

  function allowAnswer() {
    open = true;
    radios.forEach(function (radio) { radio.disabled = false; });
    status.textContent = "Choose A or B, then press Continue.";
    choices.focus();
  }

  function choose(value) {
    if (!open) { return; }
    var radio = form.querySelector("input[value=" + value + "]");
    radio.checked = true;
    radio.focus();
    next.disabled = false;
  }

  form.addEventListener("change", function () { next.disabled = !form.querySelector("input:checked"); });

  document.addEventListener("keydown", function (e) {
    if (e.altKey || e.ctrlKey || e.metaKey || covered()) { return; }  // nothing is chosen behind the prompt
    var key = e.key.length === 1 ? e.key.toUpperCase() : e.key;
    if (key === "ArrowLeft" || key === "A") { e.preventDefault(); choose("A"); }
    else if (key === "ArrowRight" || key === "B") { e.preventDefault(); choose("B"); }
    else if (key === "Enter" && e.target.tagName !== "BUTTON") {
      e.preventDefault();
      if (!next.disabled) { form.requestSubmit(next); }
    }
  });

  form.addEventListener("submit", function (e) {
    e.preventDefault();
    var chosen = form.querySelector("input:checked");
    if (!chosen || !open) { return; }
    next.disabled = true;
    status.textContent = "Saving…";
    var dropped = false;
    var send = function () {
      post(form.dataset.answer, {choice: chosen.value, batches: batches()}).then(function (response) {
        return response.json().then(function (data) { return {status: response.status, data: data}; });
      }).then(function (result) {
        if (result.status === 200) { answered = true; window.location.replace(result.data.next); return; }
        if (result.status === 425 || result.status === 503) {
          setTimeout(send, result.data.retry_after_ms || 500);
          return;
        }
        if ((result.status === 413 || result.status === 400) && !dropped && (pending.length || events.length)) {
          // Events the server will not store (too many, or a kind it does not know): the answer matters more
          // than how the clip played, so it goes again without them.
          dropped = true;
          pending = [];
          events = [];
          send();
          return;
        }
        status.textContent = result.data.error || "Could not save; please try again.";
        next.disabled = false;
      }).catch(function () {
        status.textContent = "Connection lost; retrying…";
        setTimeout(send, 2000);
      });
    };
    send();
  });

  function covered() { return !!(window.studyViewportCovered && window.studyViewportCovered()); }

  function tell(text) {
    notice.textContent = text;
    notice.hidden = false;
  }

  // The clip plays on while the page is hidden (another tab) or covered (the rotate prompt): each such stretch
  // during playback is logged as "hidden" with its length, and the participant is told once the clip is in view.
  function trackSight() {
    var now = Date.now();
    var cause = document.visibilityState === "hidden" ? "hidden" : covered() ? "covered" : "";
    if (unseenSince !== null && (!cause || !playing)) {
      log("hidden", {ms: now - unseenSince, cause: unseenCause});
      unseenMs += now - unseenSince;
      unseenSince = null;
    }
    if (cause && playing && unseenSince === null) { unseenSince = now; unseenCause = cause; }
    if (!cause && unseenMs > toldMs) {
      toldMs = unseenMs;
      tell("The video was out of sight for " + (unseenMs / 1000).toFixed(1) + " s while it played: keep this " +
           "page in view.");
    }
  }

  document.addEventListener("visibilitychange", function () {
    log("visibility", {state: document.visibilityState});
    trackSight();
  });
  window.addEventListener("viewportchange", function (e) {
    if (playing) { log("visibility", {state: e.detail.covered ? "covered" : "uncovered"}); }
    trackSight();
  });
  if (notice.dataset.failures) {  // the server's count of failed checks: said once per new failure in this tab
    try {
      if (sessionStorage.getItem("attention-failures-told") === notice.dataset.failures) { notice.hidden = true; }
      sessionStorage.setItem("attention-failures-told", notice.dataset.failures);
    } catch (ignored) { /* storage refused (a third-party frame): the notice stays */ }
  }

  window.addEventListener("beforeunload", function (e) {
    if (playing) { e.preventDefault(); e.returnValue = ""; }
  });

  if (!video) {  // reloaded after playback began: answer from memory once the clip's time has passed
    var countdown = document.getElementById("countdown");
    var opensAt = Date.now() + (config.wait_ms || 0);
    status.textContent = "";
    var tick = function () {
      var left = Math.ceil((opensAt - Date.now()) / 1000);
      if (left > 0) {
        countdown.textContent = "The choices open when the video would have ended: in " + left + " s.";
        setTimeout(tick, 250);
      } else {
        countdown.textContent = "You can answer now.";
        allowAnswer();
      }
    };
    tick();
    return;
  }

  function endStall() {
    if (stalledSince !== null) { log("stall", {ms: Date.now() - stalledSince}); stalledSince = null; }
    show("stalled", false);
  }

  video.controls = false;
  video.addEventListener("contextmenu", function (e) { e.preventDefault(); });
  video.addEventListener("timeupdate", function () {
    if (!video.seeking && video.currentTime > watched) { watched = video.currentTime; }
    if (video.duration) {
      document.getElementById("elapsed").style.width = (100 * video.currentTime / video.duration) + "%";
    }
  });
  video.addEventListener("seeking", function () {
    if (Math.abs(video.currentTime - watched) > 0.5) {
      log("seek-attempt", {to: video.currentTime});
      video.currentTime = watched;
    }
  });
  video.addEventListener("pause", function () {
    if (!video.ended && playing) { log("pause"); video.play().catch(function () {}); }
  });
  video.addEventListener("ratechange", function () { log("ratechange", {rate: video.playbackRate}); });
  video.addEventListener("enterpictureinpicture", function () { log("pip"); document.exitPictureInPicture(); });
  video.addEventListener("error", function () {
    log("error");
    show("loading", false);
    status.textContent = "The video could not be played. Please reload the page.";
  });
  video.addEventListener("waiting", function () {
    if (!playing || stalledSince !== null) { return; }
    stalledSince = Date.now();
    log("waiting");
    show("stalled", true);
  });
  video.addEventListener("playing", function () { log("playing"); endStall(); });
  video.addEventListener("ended", function () {
    endStall();
    playing = false;
    trackSight();
    log("ended");
    sendEvents(true, 1000);
    video.removeAttribute("poster");
    allowAnswer();
  });

  function begin() {
    var started = video.play();
    if (started) {
      started.catch(function () {  // a browser that wants a fresh tap (iOS): offer Play again
        play.classList.remove("gone");
        play.disabled = false;
        play.textContent = "Tap to play";
        play.onclick = function () { play.classList.add("gone"); video.play(); };
      });
    }
  }

  play.addEventListener("click", function () {
    if (window.studyViewportTooNarrow && window.studyViewportTooNarrow()) { return; }
    play.disabled = true;
    play.classList.add("gone");  // hidden, and Continue shows in its place: nothing moves
    video.focus();
    status.textContent = "";
    if (notice.dataset.failures) { notice.hidden = true; }
    log("play");
    post(video.dataset.start, {}).then(function (response) {
      if (!response.ok) { throw new Error("refused"); }
      // The clip's bytes are served only after the start was recorded.
      playing = true;
      trackSight();
      show("loading", true);
      video.addEventListener("canplaythrough", function () {
        show("loading", false);
        log("canplaythrough");
        begin();
      }, {once: true});
      if (video.dataset.webm && video.canPlayType("video/mp4") === "") { video.src = video.dataset.webm; }
      else { video.src = video.dataset.clip; }
      video.preload = "auto";
      video.load();
    }).catch(function () {
      status.textContent = "The video could not start. Please reload the page.";
    });
  });
})();
