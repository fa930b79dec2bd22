// The figures must be shown large enough to judge: the study sets the least width of video (data-min-video, in CSS
// px). The trial page gives the video the window's width, or less where the window is short, so that the video,
// Play and the choices fit without scrolling (study.css sizes it from --reserve, the page's height less the
// video's). A window that cannot show the video wide enough is asked to rotate or grow, and consent and Play are held
// back until it can. Pages that show a clip listen for "viewportchange" to know when the prompt covers it.
(function () {
  "use strict";
  var ASPECT = 1000 / 360;  // the clips' width over height, as in study.css
  var MAX_VIDEO = 1040;  // main's max-width in study.css
  // A short window may shrink the video to this share of the least width, no further: enough for a phone held
  // sideways with its browser's bars (about 340 px tall), which the width alone always let in.
  var SHORT_SHARE = 0.6;
  var minVideo = parseInt(document.body.dataset.minVideo || "0", 10);
  var prompt = document.getElementById("too-narrow");
  var state = "";

  function reserve() {
    return parseFloat(getComputedStyle(document.documentElement).getPropertyValue("--reserve")) || 0;
  }

  // What stops the video being shown large enough: "narrow", "short", or "" when nothing does.
  function problem() {
    if (!minVideo) { return ""; }
    if (Math.min(window.innerWidth, MAX_VIDEO) < minVideo) { return "narrow"; }
    if ((window.innerHeight - reserve()) * ASPECT < minVideo * SHORT_SHARE) { return "short"; }
    return "";
  }

  function update() {
    var now = problem();
    prompt.hidden = !now;
    prompt.querySelectorAll("[data-when]").forEach(function (part) { part.hidden = part.dataset.when !== now; });
    prompt.setAttribute("aria-labelledby", now === "short" ? "too-short-title" : "too-narrow-title");
    document.body.classList.toggle("narrow", !!now);
    document.querySelectorAll("form.needs-width button, #play").forEach(function (button) {
      if (now) { if (!button.disabled) { button.dataset.heldBack = "1"; button.disabled = true; } }
      else if (button.dataset.heldBack) { delete button.dataset.heldBack; button.disabled = false; }
    });
    if (now !== state) {
      state = now;
      window.dispatchEvent(new CustomEvent("viewportchange", {detail: {covered: !!now}}));
    }
  }
  window.studyViewportTooNarrow = function () { update(); return !!problem(); };
  window.studyViewportCovered = function () { return !!problem(); };
  document.querySelectorAll("form.needs-width").forEach(function (form) {
    form.addEventListener("submit", function (e) { if (problem()) { e.preventDefault(); update(); } });
  });
  window.addEventListener("resize", update);
  update();
})();
