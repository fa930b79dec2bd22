// Tells the server the participant is submitting, then lets the form or link go on; offers to copy the code.
(function () {
  "use strict";
  var code = document.getElementById("code");
  var copy = document.getElementById("copy-code");
  if (code && copy) {
    var said = document.getElementById("copy-status");
    copy.hidden = false;
    copy.addEventListener("click", function () {
      var text = code.textContent.trim();
      // Selected as well, so that a browser refusing the clipboard (an MTurk frame) leaves it ready for Ctrl+C.
      window.getSelection().selectAllChildren(code);
      var done = function () { said.textContent = "Copied: " + text; };
      var fallback = function () {
        try { if (document.execCommand("copy")) { done(); return; } } catch (ignored) { /* refused */ }
        said.textContent = "The code is selected: copy it with Ctrl+C (⌘+C on a Mac).";
      };
      if (navigator.clipboard && navigator.clipboard.writeText) { navigator.clipboard.writeText(text).then(done, fallback); }
      else { fallback(); }
    });
  }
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
