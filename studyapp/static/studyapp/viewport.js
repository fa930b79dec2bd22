// Below the study's minimum width the figures are too small to judge: ask to rotate or use a computer,
// and hold back consent and Play until the window is wide enough.
(function () {
  "use strict";
  var min = parseInt(document.body.dataset.minWidth || "0", 10);
  var prompt = document.getElementById("too-narrow");
  function tooNarrow() { return window.innerWidth < min; }
  function update() {
    var narrow = tooNarrow();
    prompt.hidden = !narrow;
    document.body.classList.toggle("narrow", narrow);
    document.querySelectorAll("form.needs-width button, #play").forEach(function (button) {
      if (narrow) { button.dataset.heldBack = "1"; button.disabled = true; }
      else if (button.dataset.heldBack) { delete button.dataset.heldBack; button.disabled = false; }
    });
  }
  window.studyViewportTooNarrow = function () { update(); return tooNarrow(); };
  document.querySelectorAll("form.needs-width").forEach(function (form) {
    form.addEventListener("submit", function (e) { if (tooNarrow()) { e.preventDefault(); update(); } });
  });
  window.addEventListener("resize", update);
  update();
})();
