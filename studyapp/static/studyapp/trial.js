// One trial: play once, no seeking or replay, answer only after the clip has ended.
// The server enforces the same rules; this only keeps an honest participant on the path.
(function () {
  "use strict";
  // The token and the wait come as JSON, the URLs as data attributes rendered from the route names.
  var config = JSON.parse(document.getElementById("trial-config").textContent);
  var video = document.getElementById("clip");
  var play = document.getElementById("play");
  var status = document.getElementById("status");
  var form = document.getElementById("answer");
  var radios = form.querySelectorAll("input[name=choice]");
  var next = document.getElementById("continue");
  var events = [];
  var watched = 0;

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

  function allowAnswer() {
    radios.forEach(function (radio) { radio.disabled = false; });
    status.textContent = "Choose A or B, then press Continue.";
  }

  form.addEventListener("change", function () { next.disabled = !form.querySelector("input:checked"); });

  form.addEventListener("submit", function (e) {
    e.preventDefault();
    var chosen = form.querySelector("input:checked");
    if (!chosen) { return; }
    next.disabled = true;
    status.textContent = "Saving…";
    var send = function () {
      var batch = events.splice(0, events.length);
      post(form.dataset.answer, {choice: chosen.value, events: batch}).then(function (response) {
        return response.json().then(function (data) { return {status: response.status, data: data}; });
      }).then(function (result) {
        if (result.status === 200) { window.location.replace(result.data.next); return; }
        if (result.status === 425) { setTimeout(send, result.data.retry_after_ms || 500); return; }
        status.textContent = result.data.error || "Could not save; please try again.";
        next.disabled = false;
      }).catch(function () {
        status.textContent = "Connection lost; retrying…";
        setTimeout(send, 2000);
      });
    };
    send();
  });

  document.addEventListener("visibilitychange", function () { log("visibility", {state: document.visibilityState}); });

  if (!video) {  // reloaded after playback began: answer from memory once the clip's time has passed
    status.textContent = "";
    setTimeout(allowAnswer, config.wait_ms || 0);
    return;
  }

  video.controls = false;
  video.addEventListener("contextmenu", function (e) { e.preventDefault(); });
  video.addEventListener("timeupdate", function () {
    if (!video.seeking && video.currentTime > watched) { watched = video.currentTime; }
  });
  video.addEventListener("seeking", function () {
    if (Math.abs(video.currentTime - watched) > 0.5) {
      log("seek-attempt", {to: video.currentTime});
      video.currentTime = watched;
    }
  });
  video.addEventListener("pause", function () {
    if (!video.ended) { log("pause"); video.play().catch(function () {}); }
  });
  video.addEventListener("ratechange", function () { log("ratechange", {rate: video.playbackRate}); });
  video.addEventListener("enterpictureinpicture", function () { log("pip"); document.exitPictureInPicture(); });
  video.addEventListener("error", function () { log("error"); status.textContent = "The video could not be played."; });
  video.addEventListener("playing", function () { log("playing"); }, {once: true});
  video.addEventListener("ended", function () {
    log("ended");
    post(video.dataset.events, {events: events.splice(0, events.length), ended: true});
    video.removeAttribute("poster");
    allowAnswer();
  });

  play.addEventListener("click", function () {
    play.disabled = true;
    play.hidden = true;
    status.textContent = "";
    log("play");
    post(video.dataset.start, {}).then(function (response) {
      if (!response.ok) { throw new Error("refused"); }
      // The server sends the clip only after start: the sources are set now.
      video.querySelectorAll("source").forEach(function (source) { source.src = source.dataset.src; });
      video.load();
      return video.play();
    }).catch(function () {
      status.textContent = "The video could not start. Please reload the page.";
    });
  });
})();
