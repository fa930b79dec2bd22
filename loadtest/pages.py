"""What a simulated browser reads from a page: its data-page marker and the trial's URLs, from the elements'
attributes (never from the page's sentences)."""
from dataclasses import dataclass
from html.parser import HTMLParser


@dataclass(frozen=True)
class Page:
    kind: str  # the body's data-page: consent, instructions, soundcheck, block, trial, done, ended, declined, ...
    action: str = ""  # where the page's form posts (consent, instructions, soundcheck, block)
    trial: int | None = None  # the trial's index, on a trial page
    answer: str = ""  # the answer's URL
    start: str = ""  # the start and events URLs, when the clip may still be played
    events: str = ""
    clip: str = ""  # the MP4's URL
    poster: str = ""
    audio: str = ""  # the sound check's tones
    fields: tuple = ()  # the form's hidden inputs, (name, value) pairs (a block screen's block)


class _Reader(HTMLParser):
    def __init__(self):
        super().__init__()
        self.found = {}

    def handle_starttag(self, tag, attrs):
        attrs = dict(attrs)
        if tag == "body":
            self.found["kind"] = attrs.get("data-page", "")
        elif tag == "video" and attrs.get("id") == "clip":
            self.found.update(start=attrs.get("data-start", ""), events=attrs.get("data-events", ""),
                              poster=attrs.get("poster", ""), clip=attrs.get("data-clip", ""))
        elif tag == "audio" and attrs.get("id") == "tones":
            self.found["audio"] = attrs.get("src", "")
        elif tag == "input" and attrs.get("type") == "hidden" and "action" in self.found:
            self.found["fields"] = self.found.get("fields", ()) + ((attrs.get("name", ""), attrs.get("value", "")),)
        elif tag == "form" and attrs.get("id") == "answer":
            self.found.update(trial=int(attrs["data-trial"]), answer=attrs.get("data-answer", ""))
        elif tag == "form" and attrs.get("action"):
            self.found.setdefault("action", attrs["action"])


def read_page(html):
    reader = _Reader()
    reader.feed(html)
    if not reader.found.get("kind"):
        raise ValueError("a page without a data-page marker")
    return Page(**reader.found)
