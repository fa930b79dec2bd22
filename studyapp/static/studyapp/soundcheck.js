// The sound check: the tones play once per press; the count can be entered once they have played.
(function () {
  "use strict";
  var audio = document.getElementById("tones");
  var button = document.getElementById("play-tones");
  var status = document.getElementById("tones-status");
  var count = document.getElementById("count");
  var send = document.getElementById("send-count");
  button.addEventListener("click", function () {
    button.disabled = true;
    status.textContent = "Playing…";
    audio.currentTime = 0;
    audio.play().catch(function () { status.textContent = "The tones could not play."; button.disabled = false; });
  });
  audio.addEventListener("ended", function () {
    status.textContent = "";
    button.disabled = false;
    button.textContent = "Play the tones again";
    count.disabled = false;
    send.disabled = false;
    count.focus();
  });
})();
