// Tells the server the participant is submitting, then lets the form or link go on.
(function () {
  "use strict";
  var target = document.getElementById("mturk-submit") || document.getElementById("prolific");
  if (!target) { return; }
  var mark = function () {
    navigator.sendBeacon ? navigator.sendBeacon(target.dataset.submitted) :
      fetch(target.dataset.submitted, {method: "POST", keepalive: true, credentials: "omit"});
  };
  target.addEventListener(target.tagName === "FORM" ? "submit" : "click", mark);
  if (target.tagName === "A") {  // Prolific: this page exists only once the last answer is stored
    setTimeout(function () { mark(); window.location.href = target.href; }, 2000);
  }
})();
