"""A whole participant run in a real browser: Debian's Chromium, driven by Playwright, on the live server.

With SCREENSHOTS=DIR the tests keep one screenshot per page type there (the README's come from this).
"""
import os
import shutil
import socket
import subprocess
import threading
import time
from pathlib import Path

import imageio_ffmpeg
import pytest
from django.conf import settings

from loadtest.listen import count_tones
from studyapp.export import response_rows
from studyapp.importing import import_study
from studyapp.models import Participant, Trial
from tests.studyapp.conftest import COUNTS

CHROMIUM = shutil.which("chromium") or "/usr/bin/chromium"
ARGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-background-networking", "--disable-quic",
        "--disable-component-update", "--disable-sync", "--no-first-run"]


pytestmark = pytest.mark.browser


@pytest.fixture(scope="module")
def browser():
    """One Chromium for the module; each test gets a fresh context (its own cookies, cache and storage)."""
    from playwright.sync_api import sync_playwright

    with pytest.MonkeyPatch.context() as patch:
        patch.setenv("DJANGO_ALLOW_ASYNC_UNSAFE", "true")  # the tests read the database while Playwright's loop runs
        with sync_playwright() as playwright:
            browser = playwright.chromium.launch(executable_path=CHROMIUM, args=ARGS)
            yield browser
            browser.close()


@pytest.fixture
def browser_page(browser):
    context = browser.new_context(viewport={"width": 1024, "height": 720})
    yield context.new_page()
    context.close()


@pytest.fixture
def snap(tmp_path):
    """Saves a screenshot of the page as NAME.png, half size, in $SCREENSHOTS (or a temporary folder)."""
    from PIL import Image

    folder = Path(os.environ.get("SCREENSHOTS") or tmp_path)
    folder.mkdir(parents=True, exist_ok=True)

    def save(page, name):
        path = folder / f"{name}.png"
        page.screenshot(path=str(path))
        with Image.open(path) as image:
            small = image.convert("RGB").resize((image.width // 2, image.height // 2), Image.LANCZOS)
        small.quantize(64).save(path, optimize=True)
    return save


@pytest.fixture(scope="module", autouse=True)
def leftover_sessions_cut(django_db_setup, django_db_blocker):
    """A media request cut off by a page reload leaves the live server's request thread holding its connection;
    on PostgreSQL that session would block dropping the test database, so the module's end cuts what is left.
    Not after each test: a test's body runs in a context Playwright's greenlets carry over to the next test's
    body, with the Django connection made there, and cutting it would fail the next test (AdminShutdown)."""
    yield
    from django.db import connection

    if connection.vendor == "postgresql":
        with django_db_blocker.unblock(), connection.cursor() as cursor:
            cursor.execute("SELECT pg_terminate_backend(pid) FROM pg_stat_activity "
                           "WHERE datname = current_database() AND pid <> pg_backend_pid()")


@pytest.fixture
def live_study(transactional_db, tiny_manifest, settings, tmp_path):
    settings.MEDIA_ROOT = tmp_path / "media"
    return import_study("demo", tiny_manifest, COUNTS, platform="mturk")


def wait_until(page, expression, timeout=10.0):
    """Polls a JS expression from the test (the page's CSP rightly forbids the eval that wait_for_function uses)."""
    from playwright.sync_api import Error

    deadline = time.monotonic() + timeout
    while True:
        try:
            if page.evaluate(expression):
                return
        except Error as error:  # the page navigated while we asked: ask the new page
            if "context was destroyed" not in str(error):
                raise
        if time.monotonic() > deadline:
            raise AssertionError(f"timed out waiting for {expression}")
        time.sleep(0.05)


def current_trial():
    return Participant.objects.get(worker_id="WB").current_trial()


def choose_for(trial):
    stimulus = trial.stimulus
    if not trial.task.tested:
        return "A" if stimulus.target_side == "left" else "B"
    return "A"


def assert_choice_disabled(page):
    assert page.locator("input[name=choice]").first.is_disabled()
    assert page.locator("#continue").is_disabled()


def enter(page, url, worker="WB"):
    page.goto(f"{url}/s/demo/?workerId={worker}&assignmentId=A{worker}&hitId=H1"
              "&turkSubmitTo=https%3A%2F%2Fworkersandbox.mturk.com")


def play_tones(page):
    """Plays the tones through the page's own button and waits for its 'ended' handler: at 16 times the speed
    (the most Chromium allows), so that the 7-s audio takes under half a second; what is counted is the audio."""
    page.evaluate("(tones => { tones.defaultPlaybackRate = tones.playbackRate = 16; })"
                  "(document.getElementById('tones'))")
    page.click("#play-tones")
    try:  # the audio comes from the live server, which the other test process may keep busy for seconds
        wait_until(page, "!document.getElementById('count').disabled", timeout=30.0)
    except AssertionError as error:
        state = page.evaluate("(a => ({ready: a.readyState, network: a.networkState, time: a.currentTime, "
                              "paused: a.paused, ended: a.ended, error: a.error && a.error.code}))"
                              "(document.getElementById('tones'))")
        raise AssertionError(f"{error}; the tones' audio: {state}; the page says "
                             f"{page.text_content('body')[:300]!r}") from None


def heard_tones(page, url):
    """What a listener counts: the tones in the audio the page plays, fetched as the page fetched it."""
    return count_tones(page.request.get(url + page.get_attribute("#tones", "src")).body())


def marker(page):
    wait_until(page, "document.body && document.body.dataset.page")
    return page.evaluate("document.body.dataset.page")


def throttle(cdp, bytes_per_s):
    """Chromium's own network emulation, through the DevTools protocol; -1: no limit."""
    cdp.send("Network.emulateNetworkConditions", {"offline": False, "latency": 0 if bytes_per_s < 0 else 200,
                                                   "downloadThroughput": bytes_per_s, "uploadThroughput": -1})


class Line:
    """A TCP relay between the browser and the live server whose speed the test sets: ``rate`` bytes per second
    (None: as fast as it goes), and ``cut`` to stop passing bytes. Chromium's own emulation cannot cut a response
    mid-way: changing its conditions hands over what it held back."""

    def __init__(self, target):
        self.target, self.rate, self.cut = target, None, threading.Event()
        self.listener = socket.create_server(("127.0.0.1", 0))
        self.url = f"http://localhost:{self.listener.getsockname()[1]}"
        threading.Thread(target=self.accept, daemon=True).start()

    def accept(self):
        while True:
            try:
                browser, _ = self.listener.accept()
            except OSError:
                return
            server = socket.create_connection(self.target)
            threading.Thread(target=self.pump, args=(browser, server, False), daemon=True).start()
            threading.Thread(target=self.pump, args=(server, browser, True), daemon=True).start()

    def pump(self, source, sink, downstream):
        try:
            while data := source.recv(4096):
                while downstream and self.cut.is_set():
                    time.sleep(0.02)
                if downstream and self.rate:
                    time.sleep(len(data) / self.rate)
                sink.sendall(data)
        except OSError:
            pass
        finally:
            for end in (source, sink):
                try:
                    end.shutdown(socket.SHUT_RDWR)
                except OSError:
                    pass

    def close(self):
        self.listener.close()


def lengthen(stimulus, times):
    """Loops the stimulus's clip files ``times`` over in place: long enough that Chromium plays before it has them."""
    for relative in filter(None, [stimulus.mp4, stimulus.webm]):
        path = Path(settings.MEDIA_ROOT) / relative
        longer = path.with_name("longer" + path.suffix)
        subprocess.run([imageio_ffmpeg.get_ffmpeg_exe(), "-nostdin", "-y", "-loglevel", "error", "-stream_loop",
                        str(times - 1), "-i", str(path), "-c", "copy", "-movflags", "+faststart", str(longer)],
                       check=True)
        longer.replace(path)


def test_a_participant_completes_the_study_in_chromium(live_server, live_study, browser_page, snap):
    page = browser_page
    line = Line((live_server.thread.host, live_server.thread.port))
    enter(page, line.url)
    snap(page, "consent")
    page.click("text=I agree to take part")
    page.wait_for_selector("text=Instructions")
    snap(page, "instructions")
    page.click("button:has-text('Start')")
    page.wait_for_selector("text=Sound check")
    snap(page, "soundcheck")
    play_tones(page)
    page.fill("#count", str(heard_tones(page, live_server.url)))
    page.click("#send-count")
    total = Participant.objects.get(worker_id="WB").trials.count()
    blocks, reloaded, throttled, stalled = [], False, None, None
    for number in range(total):
        if marker(page) == "block":
            blocks.append(page.inner_text("h1"))
            assert page.locator("figure.example img").count() == 1
            if len(blocks) == 1:
                snap(page, "block")
            page.click("button:has-text('Begin')")
        page.wait_for_selector("text=Video")
        assert marker(page) == "trial"
        trial = current_trial()
        label = page.inner_text(".progress")
        assert " · Video " in label and (label.startswith("Practice") or label.startswith("Part "))
        if not trial.task.tested:
            assert page.inner_text("#question") == "Follow the instruction in the video."
        assert_choice_disabled(page)
        if number == 4:
            throttled = trial.index
            cdp = page.context.new_cdp_session(page)
            cdp.send("Network.enable")
            throttle(cdp, 8000)  # a slow line: the 25-kB clip takes over 3 s to arrive
        if number == 5:
            stalled = trial.index
            lengthen(trial.stimulus, 5)
            size = (Path(settings.MEDIA_ROOT) / trial.stimulus.mp4).stat().st_size
            line.rate = size * 3 // 16  # 1.5 times the bit rate: Chromium plays before the whole file is there
        page.click("#play")
        if number == 4:
            page.wait_for_selector("#loading:not([hidden])", timeout=5000)
            snap(page, "loading")
        wait_until(page, "document.getElementById('clip').currentTime > 0", timeout=60)
        assert_choice_disabled(page)  # playing: no answer yet
        if number == 4:
            throttle(cdp, -1)
            cdp.detach()
        if number == 5:
            line.cut.set()  # the line drops: playback runs out of data
            page.wait_for_selector("#stalled:not([hidden])", timeout=20000)
            assert page.is_visible("text=Waiting for the video…")
            snap(page, "stalled")
            time.sleep(0.5)
            line.rate = None
            line.cut.clear()
            page.wait_for_selector("#stalled", state="hidden", timeout=20000)
        if number == 0:
            snap(page, "trial")
        if number == 2 and not reloaded:
            reloaded = True
            page.reload()
            page.wait_for_selector("text=already been played")
            assert page.locator("video").count() == 0  # not played again
            assert "choices open" in page.inner_text("#countdown")
            snap(page, "reloaded")
        else:
            wait_until(page, "document.getElementById('clip').ended", timeout=60)
        wait_until(page, "!document.querySelector('input[name=choice]').disabled", timeout=20)
        if number % 2:  # by keyboard: the choice, then Enter
            page.keyboard.press("ArrowLeft" if choose_for(trial) == "A" else "ArrowRight")
            assert page.is_checked(f"input[value={choose_for(trial)}]")
            page.keyboard.press("Enter")
        else:
            page.check(f"input[value={choose_for(trial)}]")
            page.click("#continue")
        wait_until(page, f"!document.querySelector('#answer[data-trial=\"{trial.index}\"]')")
    page.wait_for_selector("text=Thank you!")
    snap(page, "done")
    page.context.grant_permissions(["clipboard-read", "clipboard-write"])
    page.click("#copy-code")
    code = Participant.objects.get(worker_id="WB").code
    page.wait_for_selector(f"text=Copied: {code}")
    assert page.evaluate("navigator.clipboard.readText()") == code
    page.set_viewport_size({"width": 390, "height": 844})  # no video ahead: the code stays readable upright
    assert page.inner_text("#code") == code and not page.is_visible(".too-narrow")
    line.close()
    assert blocks == ["Practice for part 1", "Practice for part 2", "Part 1 of 2", "Part 2 of 2"]
    assert page.locator("form#mturk-submit").get_attribute("action") == \
        "https://workersandbox.mturk.com/mturk/externalSubmit"
    participant = Participant.objects.get(worker_id="WB")
    assert participant.status == "completed" and participant.attention_failures == 0
    trials = Trial.objects.filter(participant=participant)
    assert trials.filter(answered_at__isnull=True).count() == 0
    assert trials.filter(interrupted=True).count() == 1 and trials.get(index=2).interrupted
    for trial in trials.exclude(index=2):
        assert trial.media_requested_at and trial.started_at and trial.ended_at
        assert trial.answered_at >= trial.started_at
        assert {"play", "playing", "ended"} <= {e["type"] for e in trial.client_events}
    assert participant.sound_check_passed and participant.sound_check_attempts == 1
    # Chromium reports canplaythrough for these 1-s clips only once they are wholly buffered, so the slow line
    # shows as loading time before playback, not as a stall during it.
    events = trials.get(index=throttled).client_events
    loaded = next(e["t"] for e in events if e["type"] == "canplaythrough")
    assert loaded - next(e["t"] for e in events if e["type"] == "play") > 1000
    row = next(r for r in response_rows(live_study) if r["trial_index"] == throttled)
    assert {"stalls", "stall_ms", "hidden_ms", "pauses", "rate_changes", "seek_attempts"} <= set(row)
    row = next(r for r in response_rows(live_study) if r["trial_index"] == stalled)
    assert row["stalls"] >= 1 and row["stall_ms"] > 500
    assert trials.get(index=stalled).media_bytes <= trials.get(index=stalled).media_allowance(size)


def test_a_muted_participant_fails_the_sound_check_and_is_told_to_return_the_hit(live_server, live_study,
                                                                                  browser_page, snap):
    page = browser_page
    enter(page, live_server.url, worker="WM")
    page.click("text=I agree to take part")
    page.click("button:has-text('Start')")
    page.wait_for_selector("text=Sound check")
    for attempt in range(3):
        page.evaluate("document.getElementById('tones').muted = true")
        play_tones(page)
        page.fill("#count", "0")  # heard nothing
        page.click("#send-count")
        if attempt < 2:
            page.wait_for_selector(f"text=attempt {attempt + 2} of 3")
    page.wait_for_selector("text=The study has ended")
    assert "return the HIT" in page.inner_text("main")
    page.set_viewport_size({"width": 390, "height": 844})
    assert page.is_visible("text=return the HIT") and not page.is_visible(".too-narrow")
    page.set_viewport_size({"width": 1024, "height": 720})
    snap(page, "ended")
    participant = Participant.objects.get(worker_id="WM")
    assert participant.status == "flagged" and participant.sound_check_passed is False
    assert participant.trials.filter(served_at__isnull=False).count() == 0


def test_a_misclicked_decline_can_be_undone(live_server, live_study, browser_page, snap):
    page = browser_page
    enter(page, live_server.url, worker="WD")
    page.click("text=I do not agree")
    page.wait_for_selector("text=You chose not to take part")
    snap(page, "declined")
    page.click("text=I agree to take part after all")
    page.wait_for_selector("text=Instructions")
    assert Participant.objects.get(worker_id="WD").status == "consented"


def test_a_phone_held_upright_is_asked_to_rotate(live_server, live_study, browser_page, snap):
    page = browser_page
    page.set_viewport_size({"width": 390, "height": 844})
    enter(page, live_server.url, worker="WP")
    assert page.is_visible("text=Please rotate your device or use a computer")
    assert page.is_visible(f".too-narrow >> text={live_study.title}")  # the prompt names the study
    assert page.locator("button[value=yes]").is_disabled()
    snap(page, "rotate")
    assert not Participant.objects.filter(worker_id="WP").exists()
    page.set_viewport_size({"width": 900, "height": 400})  # turned sideways
    wait_until(page, "!document.querySelector('button[value=yes]').disabled")
    assert not page.is_visible("text=Please rotate your device")
    page.set_viewport_size({"width": 768, "height": 1024})  # an iPad held upright: the video fits its width
    assert not page.is_visible(".too-narrow") and not page.locator("button[value=yes]").is_disabled()
    page.set_viewport_size({"width": 900, "height": 300})  # too short for the video, even sized to the height
    page.wait_for_selector("text=Please make the window taller")
    assert page.locator("button[value=yes]").is_disabled()
    assert not page.is_visible("text=Please rotate your device")


SCREENS = {  # Playwright's context options: a laptop, a phone held sideways, a tablet held upright
    "laptop": {"viewport": {"width": 1366, "height": 768}},
    "phone": {"viewport": {"width": 844, "height": 390}, "has_touch": True, "is_mobile": True},
    "phone-with-bars": {"viewport": {"width": 844, "height": 340}, "has_touch": True, "is_mobile": True},
    "tablet": {"viewport": {"width": 820, "height": 1180}, "has_touch": True, "is_mobile": True},
    "short-window": {"viewport": {"width": 1280, "height": 520}},  # the video sized to the height, with a mouse
}

# Where the video, Play, the choices and Continue lie, and how tall the page is.
LAYOUT = """(() => {
  const box = selector => { const b = document.querySelector(selector).getBoundingClientRect();
                            return [b.left, b.top, b.right, b.bottom]; };
  return {width: innerWidth, height: innerHeight, page: document.scrollingElement.scrollHeight,
          boxes: {video: box("#clip"), play: box("#play"), a: box(".side-a"), b: box(".side-b"),
                  continue: box("#continue")},
          parts: {head: box(".trial-head"), question: box("#question"), status: box("#status"), main: box("main")}};
})()"""


def assert_fits(layout):
    assert layout["page"] <= layout["height"], f"the page scrolls: {layout}"
    for name, (left, top, right, bottom) in layout["boxes"].items():
        assert 0 <= left < right <= layout["width"] and 0 <= top < bottom <= layout["height"], \
            f"{name} is not inside the {layout['width']}x{layout['height']} window: {layout}"


def pass_sound_check(page, url):
    """From the instructions through the sound check, the tones counted from the audio the page fetched."""
    page.click("button:has-text('Start')")
    page.wait_for_selector("text=Sound check")
    play_tones(page)
    page.fill("#count", str(heard_tones(page, url)))
    page.click("#send-count")


def to_first_trial(page, url, worker):
    enter(page, url, worker=worker)
    page.click("text=I agree to take part")
    pass_sound_check(page, url)
    page.click("button:has-text('Begin')")
    page.wait_for_selector("#clip")
    return Participant.objects.get(worker_id=worker).current_trial()


def watch_and_answer(page, trial):
    wait_until(page, "document.getElementById('clip').ended", timeout=60)
    wait_until(page, "!document.querySelector('input[name=choice]').disabled", timeout=20)
    page.click(f"label.side-{choose_for(trial).lower()}")
    page.click("#continue")
    wait_until(page, f"!document.querySelector('#answer[data-trial=\"{trial.index}\"]')")


def tell_visibility(page, state):
    """Headless Chromium never hides a page (neither for another tab in front nor for a minimised window), so the
    page is told what the browser would tell it on a tab switch."""
    page.evaluate(f"""(() => {{
        Object.defineProperty(document, "visibilityState", {{configurable: true, get: () => "{state}"}});
        document.dispatchEvent(new Event("visibilitychange")); }})()""")


def unseen_events(trial):
    trial.refresh_from_db()
    return [e for e in trial.client_events if e["type"] == "hidden"]


@pytest.mark.parametrize("screen", SCREENS)
def test_the_video_play_and_the_choices_fit_the_screen_while_the_clip_plays(live_server, live_study, browser,
                                                                            snap, screen):
    context = browser.new_context(**SCREENS[screen])
    page = context.new_page()
    try:
        trial = to_first_trial(page, live_server.url, worker=f"W{screen}")
        lengthen(trial.stimulus, 4)  # 4 s: time to measure and to turn the device while it plays
        touch = "has_touch" in SCREENS[screen]
        assert page.is_visible(".keys") is not touch  # no keyboard hint on a touch screen
        total = Participant.objects.get(worker_id=f"W{screen}").trials_total
        assert page.inner_text(".progress").endswith(f" · Trial 1 of {total}")
        assert page.get_by_role("radio", name="A (left figure)").count() == 1
        assert page.get_by_role("radio", name="B (right figure)").count() == 1
        assert_fits(page.evaluate(LAYOUT))
        page.click("#play")
        wait_until(page, "document.getElementById('clip').currentTime > 0", timeout=60)
        playing = page.evaluate(LAYOUT)
        assert page.evaluate("!document.getElementById('clip').ended")
        assert_fits(playing)
        left, top, right, bottom = playing["boxes"]["video"]
        assert right - left >= 0.6 * (live_study.min_viewport_px - 32)  # the least a short window may show
        snap(page, f"trial-{screen}")
        if screen.startswith("phone"):  # turned upright mid-clip: the prompt covers the video, then sideways again
            page.set_viewport_size({"width": 390, "height": 844})
            page.wait_for_selector("text=Please rotate your device or use a computer")
            snap(page, f"rotated-mid-clip-{screen}")
            time.sleep(0.8)
            page.set_viewport_size(SCREENS[screen]["viewport"])
        else:  # another tab in front mid-clip
            tell_visibility(page, "hidden")
            time.sleep(0.8)
            if screen == "tablet":  # back only after the clip ended unseen
                wait_until(page, "document.getElementById('clip').ended", timeout=60)
                assert page.is_hidden("#notice")
            tell_visibility(page, "visible")
        page.wait_for_selector("#notice:has-text('out of sight')", timeout=5000)
        if screen != "tablet":
            assert page.evaluate("!document.getElementById('clip').ended")  # told while the clip still plays
        assert_fits(page.evaluate(LAYOUT))
        snap(page, f"told-{screen}")
        watch_and_answer(page, trial)
        cause = "covered" if screen.startswith("phone") else "hidden"
        assert [e["cause"] for e in unseen_events(trial)] == [cause]
        assert unseen_events(trial)[0]["ms"] >= 700
        pseudonym = Participant.objects.get(worker_id=f"W{screen}").pseudonym
        row = next(r for r in response_rows(live_study)
                   if r["participant"] == pseudonym and r["trial_index"] == trial.index)
        assert row["hidden_ms"] >= 700
    finally:
        context.close()
