"""How many of a set's stimuli a file size alone names, before and after padding (stimuli.padding).

Prints, per file kind (MP4, WebM, poster), the share of stimuli whose file size no other stimulus has, in the set
as given and after ``pad_set`` on a copy, and what padding added. Give it a set rendered without the padding pass
(e.g. by an earlier renderer) to see both sides; the goal is at most 20 % after.
Run: .venv/bin/python bench/size_buckets.py OUT_DIR   (a folder with manifest.json and media/)
"""
import argparse
import json
import shutil
import tempfile
from pathlib import Path

from stimuli.padding import RATIO, pad_set, unique_share

KINDS = ("mp4", "webm", "poster")


def sizes(out_dir, entries):
    return {kind: [(out_dir / e["files"][kind]).stat().st_size for e in entries if e["files"].get(kind)]
            for kind in KINDS}


def main(out_dir):
    out_dir = Path(out_dir)
    entries = json.loads((out_dir / "manifest.json").read_text())["stimuli"]
    before = sizes(out_dir, entries)
    with tempfile.TemporaryDirectory() as scratch:
        copy = Path(scratch)
        shutil.copytree(out_dir / "media", copy / "media")
        pad_set(copy / "media", [e["id"] for e in entries], webm=bool(before["webm"]))
        after = sizes(copy, entries)
    print(f"{len(entries)} stimuli in {out_dir}; buckets {100 * (RATIO - 1):.0f} % apart")
    print(f"{'kind':8}{'unique before':>15}{'unique after':>14}{'bytes added':>13}")
    for kind in KINDS:
        if not before[kind]:
            continue
        added = sum(after[kind]) / sum(before[kind]) - 1
        print(f"{kind:8}{unique_share(before[kind]):>14.0%} {unique_share(after[kind]):>13.0%} {added:>+12.1%}")


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("out_dir", nargs="?", default="var/demo-stimuli",
                        help="a rendered set: a folder with manifest.json and media/ (default: the demo's)")
    arguments = parser.parse_args()
    if not (Path(arguments.out_dir) / "manifest.json").is_file():
        parser.error(f"{arguments.out_dir} has no manifest.json: give the folder a set was rendered into")
    main(arguments.out_dir)
