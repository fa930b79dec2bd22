"""The gallery's choice of stimuli: filters by task, practice, speaker, system, target side and checked mark,
then pages. Filter values the study has no stimulus for are refused as unknown, never silently ignored."""
from dataclasses import dataclass, fields

from django.core.paginator import Paginator

from .models import Stimulus

PER_PAGE = 24  # a contact sheet's rows, and few enough posters to load at once


class UnknownFilter(ValueError):
    pass


@dataclass(frozen=True)
class Filters:
    """What the gallery shows; "" for any."""

    task: str = ""
    training: str = ""  # "yes" or "no"
    speaker: str = ""
    system: str = ""
    side: str = ""  # the target's side
    checked: str = ""  # "yes" or "no"

    @classmethod
    def from_query(cls, query, options) -> "Filters":
        """The filters a query string asks for, each one of ``options`` (choices()); UnknownFilter otherwise."""
        values = {}
        for field in fields(cls):
            value = query.get(field.name, "")
            if value and value not in options[field.name]:
                raise UnknownFilter(f"{field.name} must be one of {', '.join(options[field.name])}, not {value!r}")
            values[field.name] = value
        return cls(**values)

    def query(self) -> dict[str, str]:
        return {field.name: getattr(self, field.name) for field in fields(self) if getattr(self, field.name)}

    def keeps(self, stimulus) -> bool:
        wanted = {"task": stimulus.task, "training": "yes" if stimulus.training else "no", "speaker": stimulus.speaker,
                  "system": stimulus.system, "side": stimulus.target_side,
                  "checked": "yes" if stimulus.checked_at else "no"}
        return all(not getattr(self, name) or getattr(self, name) == value for name, value in wanted.items())


LISTED = ("task", "training", "speaker", "left", "right", "target_side", "checked_at", "pair")


def choices(study) -> dict[str, list[str]]:
    stimuli = list(Stimulus.objects.filter(study=study).only(*LISTED))
    return {"task": sorted({s.task for s in stimuli}), "training": ["yes", "no"],
            "speaker": sorted({s.speaker for s in stimuli}), "system": sorted({s.system for s in stimuli} - {""}),
            "side": ["left", "right"], "checked": ["yes", "no"]}


def select(study, filters: Filters, page_number):
    """The page (a Django Page of Stimulus rows, in the study's order) of the stimuli the filters keep."""
    kept = [s.pk for s in Stimulus.objects.filter(study=study).only(*LISTED).order_by(
        "task", "training", "pair", "target_side") if filters.keeps(s)]
    page = Paginator(kept, PER_PAGE).get_page(page_number)
    rows = Stimulus.objects.in_bulk(list(page.object_list))
    page.object_list = [rows[pk] for pk in page.object_list]  # type: ignore[misc]  # the page's rows, not ids
    return page, len(kept)


def check(stimulus, user, now, checked=True):
    """Marks the stimulus as checked by ``user`` (its username) at ``now``, or clears the mark."""
    stimulus.checked_at, stimulus.checked_by = (now, user) if checked else (None, "")
    stimulus.save(update_fields=["checked_at", "checked_by"])


def contact_sheet(stimuli, path_of):
    """One PNG of the stimuli's contact rows stacked in order (those without one left out), or None."""
    from PIL import Image

    rows = []
    for stimulus in stimuli:
        if stimulus.contact:
            with Image.open(path_of(stimulus.contact)) as image:
                rows.append(image.convert("RGB"))
    if not rows:
        return None
    sheet = Image.new("RGB", (max(r.width for r in rows), sum(r.height for r in rows)), (255, 255, 255))
    top = 0
    for row in rows:
        sheet.paste(row, (0, top))
        top += row.height
    return sheet
