"""The server's work per participant, in figures a busy machine barely changes: CPU time and database queries.

- path: N participants walked one after another through the real views (Django's test client, in this process, on a
  SQLite file), making the simulator's requests (loadtest.participants: entry, consent, instructions, sound check,
  block screens, and per trial its page, poster, start, clip, 'ended' event and answer), the clip's wait skipped by
  moving its start back. Printed: CPU ms (this process's, median) and queries per request of each view, and per
  participant's whole path.
- allocation: one enrolment (Participant.objects.enroll: the study's lock, the design, the trials written) on a set of
  800 stimuli planned over the demo data (two systems, 1-s windows every 0.5 s; not rendered), with the paper's counts
  and --active participants already in the study: the design's CPU ms on fixed seeds, and an enrolment's CPU ms and
  how long it holds the study's lock (the lock's time is wall time, which the machine's load lengthens).
The set for the path is bench/soak.py's paced one (12-s clips, 7 trials), rendered once (about 3 min) or given with
--set MANIFEST. With --baseline REV (e.g. main), the same is measured on that revision (git archive into a temporary
folder) at the same time, in a second process, and printed beside this tree's figures.
Run: .venv/bin/python bench/requests.py [--participants 30] [--active 300] [--baseline main] [--set MANIFEST]
"""
import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from collections import defaultdict
from datetime import timedelta
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
PAPER_COUNTS = {"training_turing": 3, "training_match": 3, "turing": 20, "match": 10, "attention": 2}
SOAK_COUNTS = ("--training-turing", "1", "--training-match", "1", "--turing", "2", "--match", "2", "--attention", "1")


def setup(tree, tmp):
    """Django set up on a fresh SQLite file, with the code of ``tree``."""
    sys.path.insert(0, str(tree))
    os.chdir(tree)
    os.environ.update({"DEBUG": "0", "SECRET_KEY": "bench-" + "k" * 60, "ALLOWED_HOSTS": "testserver",
                       "SECURE_SSL_REDIRECT": "0", "SQLITE_PATH": str(tmp / "db.sqlite3"),
                       "MEDIA_ROOT": str(tmp / "media"), "STATIC_ROOT": str(tmp / "static"),
                       "ENROLMENTS_PER_ADDRESS": "0", "DJANGO_SETTINGS_MODULE": "studyapp.settings"})
    (tmp / "static").mkdir(exist_ok=True)
    import django
    from django.core.management import call_command

    django.setup()
    call_command("migrate", verbosity=0)


def render_set(tmp):
    """bench/soak.py's paced set: 12-s clips of two fragments every 2 s, MP4 only, at 320×116."""
    data = ROOT / "demo" / "gestures-from-speech" / "gruber"
    source = tmp / "source.csv"
    source.write_text("speaker,fragment,condition,poses,audio\n" + "".join(
        f"gruber,{f},{c},{data}/{p}_interval_{f}.txt,{data}/{f}.wav\n"
        for f in ("1845", "3821") for c, p in (("ground_truth", "gt"), ("gan", "prediction"))))
    env = {**os.environ, "DEBUG": "1", "SQLITE_PATH": str(tmp / "render.sqlite3"), "MEDIA_ROOT": str(tmp / "media")}
    subprocess.run([sys.executable, "manage.py", "render_stimuli", str(source), str(tmp / "set"), "--seconds", "12",
                    "--stride", "2", "--width", "320", "--height", "116", "--training", "2", "--attention", "1",
                    "--no-webm"], cwd=ROOT, env=env, check=True, capture_output=True)
    return tmp / "set" / "manifest.json"


def walk_path(manifest, participants):
    """{view: ([CPU s], [queries])} over ``participants`` walked through the study's views, and the per-path lists."""
    from django.core.management import call_command
    from django.db import connection
    from django.db.models import F
    from django.test import Client
    from django.test.utils import CaptureQueriesContext
    from django.urls import resolve

    from loadtest.listen import count_tones
    from loadtest.pages import read_page
    from studyapp.models import Trial

    call_command("create_study", "paced", str(manifest), *SOAK_COUNTS, "--platform", "mturk", "--link",
                 stdout=open(os.devnull, "w"))
    cpu, queries = defaultdict(list), defaultdict(list)

    def request(client, method, path, **data):
        name = resolve(path.split("?")[0]).url_name or path
        view = {"participant": "page", "entry": f"entry {method.upper()}"}.get(name, name)
        with CaptureQueriesContext(connection) as captured:
            started = time.process_time()
            response = getattr(client, method)(path, **data)
            body = b"".join(response.streaming_content) if response.streaming else response.content
            cpu[view].append(time.process_time() - started)
        queries[view].append(len(captured.captured_queries))
        return response, body

    def post_json(client, path, body):
        return request(client, "post", path, data=body, content_type="application/json")

    paths = []
    for k in range(participants):
        client, worker = Client(), f"W{k}"
        params = {"workerId": worker, "assignmentId": f"A{k}", "hitId": "H", "turkSubmitTo":
                  "https://workersandbox.mturk.com"}
        before = sum(map(sum, cpu.values())), sum(map(sum, queries.values()))
        request(client, "get", "/s/paced/", data=params)
        response, _ = request(client, "post", "/s/paced/", data={**params, "consent": "yes"})
        location = response.url
        token = location.strip("/").split("/")[-1]
        _, html = request(client, "get", location)
        request(client, "post", read_page(html.decode()).action)
        while True:
            _, html = request(client, "get", location)
            page = read_page(html.decode())
            if page.kind in ("done", "ended"):
                break
            if page.kind == "soundcheck":
                _, audio = request(client, "get", page.audio)
                request(client, "post", page.action, data={"count": count_tones(audio)})
            elif page.kind == "block":
                request(client, "post", page.action, data=dict(page.fields))
            else:
                request(client, "get", page.poster)
                post_json(client, page.start, {"token": token})
                request(client, "get", page.clip, HTTP_RANGE="bytes=0-")
                Trial.objects.filter(participant__worker_id=worker, index=page.trial).update(
                    started_at=F("started_at") - timedelta(seconds=13))  # the clip has played
                post_json(client, page.events, {"token": token, "events": [{"type": "ended"}], "ended": True})
                response, body = post_json(client, page.answer, {"token": token, "choice": "A", "events": []})
                if response.status_code != 200:
                    raise RuntimeError(f"the answer got {response.status_code}: {body[:200]!r}")
                location = json.loads(body)["next"]
        paths.append((sum(map(sum, cpu.values())) - before[0], sum(map(sum, queries.values())) - before[1]))
    return {"views": {view: (cpu[view], queries[view]) for view in cpu}, "paths": paths}


def large_set(tmp):
    """A study of about 800 stimuli, planned (not rendered) over the demo data's three fragments with two systems."""
    from stimuli.clip import RenderSettings
    from stimuli.pairs import plan
    from stimuli.source import read_source
    from stimuli.stimulus import manifest_entry
    from studyapp.importing import _stimulus
    from studyapp.models import Study

    data = ROOT / "demo" / "gestures-from-speech" / "gruber"
    source = tmp / "large.csv"
    source.write_text("speaker,fragment,condition,poses,audio\n" + "".join(
        f"gruber,{f},{c},{data}/{p}_interval_{f}.txt,{data}/{f}.wav\n" for f in ("1845", "3821", "3838")
        for c, p in (("ground_truth", "gt"), ("gan", "prediction"), ("gan_b", "prediction"))))
    entries = [manifest_entry(order, f"s{k:04d}", RenderSettings(seconds=1.0), None) for k, order in enumerate(
        o for pair in plan(read_source(source, seconds=1.0, silent=True), 1.0, 0.5, 1, 8, 4) for o in pair.orders())]
    study = Study.objects.create(slug="large", sound_check=False, platform="mturk", **PAPER_COUNTS)
    for entry in entries:
        _stimulus(entry, study=study, mp4=f"{entry['id']}.mp4", poster=f"{entry['id']}.jpg").save()
    return study, len(entries)


def allocation(tmp, active, enrolments=10, seeds=20):
    """On the large set with ``active`` participants in the study: the design's CPU ms for the same ``seeds`` (its
    draws depend on the seed, so every tree is timed on the same ones), and over ``enrolments`` new participants
    (their seeds random) the mean CPU ms of an enrolment and the mean ms from taking the study's lock to the commit."""
    from django.db import connection
    from django.utils import timezone

    from studyapp import design
    from studyapp.models import Identity, Participant

    study, stimuli = large_set(tmp)
    now = timezone.now()
    for k in range(active):
        Participant.objects.enroll(study, Identity("mturk", f"ACTIVE{k}", f"A{k}", "H"), now)
    candidates, counts, shown = study.candidates(), study.counts(), study.pair_counts(now)
    started = time.process_time()
    for seed in range(seeds):
        design.design(candidates, counts, shown, seed)
    design_cpu = (time.process_time() - started) / seeds
    locked: list[float] = []

    def lock_taken(execute, sql, params, many, context):  # SQLite's BEGIN IMMEDIATE, PostgreSQL's FOR UPDATE
        if not locked and (sql.startswith("BEGIN") or "FOR UPDATE" in sql):
            locked.append(time.perf_counter())
        return execute(sql, params, many, context)

    cpu, held = [], []
    for k in range(enrolments):
        locked.clear()
        started = time.process_time()
        with connection.execute_wrapper(lock_taken):
            Participant.objects.enroll(study, Identity("mturk", f"NEW{k}", f"N{k}", "H"), now)
        cpu.append(time.process_time() - started)
        held.append(time.perf_counter() - locked[0])  # enroll returns as it commits
    return {"stimuli": stimuli, "active": active, "design": design_cpu, "cpu": statistics.mean(cpu),
            "held": statistics.mean(held), "enrolments": enrolments, "seeds": seeds}


def measure(options):
    with tempfile.TemporaryDirectory() as tmp:
        setup(options["tree"], Path(tmp))
        out = walk_path(options["set"], options["participants"])
        if (Path(options["tree"]) / "stimuli" / "stimulus.py").is_file():
            out["allocation"] = allocation(Path(tmp), options["active"])
        else:  # a revision from before the module that plans the large set
            out["allocation"] = {"error": "this revision has no stimuli/stimulus.py"}
    return out


def start(tree, args):
    """This script's measurement of ``tree``, in a subprocess; its result comes from finish()."""
    options = {"tree": str(tree), "set": str(args.set.resolve()), "participants": args.participants,
               "active": args.active}
    return subprocess.Popen([sys.executable, str(Path(__file__).resolve()), "--measure", json.dumps(options)],
                            cwd=tree, stdout=subprocess.PIPE, text=True)


def finish(process):
    out, _ = process.communicate()
    if process.returncode:
        sys.exit(f"a measurement failed (exit {process.returncode})")
    return json.loads(out.strip().splitlines()[-1])


def checkout(revision, folder):
    """``revision``'s tree (git archive) in ``folder``."""
    tree = folder / "tree"
    tree.mkdir()
    archive = subprocess.run(["git", "archive", revision], cwd=ROOT, check=True, capture_output=True).stdout
    subprocess.run(["tar", "-x", "-C", str(tree)], input=archive, check=True)
    return tree


def ms(values):
    return 1000 * statistics.median(values)


def report(results):
    names = list(results)
    print(f"{'per request':22}" + "".join(f"{name:>26}" for name in names))
    print(f"{'view':22}" + "".join(f"{'CPU ms':>12}{'queries':>9}{'n':>5}" for _ in names))
    views = dict.fromkeys(view for result in results.values() for view in result["views"])
    for view in views:
        row = f"{view:22}"
        for name in names:
            cpu, queries = results[name]["views"].get(view, ([], []))
            row += f"{ms(cpu):12.2f}{statistics.mean(queries):9.2f}{len(cpu):5}" if cpu else f"{'':26}"
        print(row)
    row = f"{'participant path':22}"
    for name in names:
        paths = results[name]["paths"]
        row += f"{ms([c for c, _ in paths]):12.1f}{statistics.median(q for _, q in paths):9.0f}{len(paths):5}"
    print(row)
    for name in names:
        a = results[name]["allocation"]
        if "error" in a:
            print(f"allocation ({name}): not measured ({a['error']})")
        else:
            print(f"allocation ({name}): {a['stimuli']} stimuli, {a['active']} participants active: the design "
                  f"{1000 * a['design']:.1f} ms CPU (mean of {a['seeds']} seeds); an enrolment "
                  f"{1000 * a['cpu']:.1f} ms CPU, the study's lock held {1000 * a['held']:.1f} ms "
                  f"(means of {a['enrolments']})")

def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--participants", type=int, default=30)
    parser.add_argument("--active", type=int, default=300, help="participants in the large study before the timing")
    parser.add_argument("--set", type=Path, help="the paced set's manifest.json (default: render it)")
    parser.add_argument("--baseline", help="a git revision measured the same way, side by side")
    parser.add_argument("--measure", help=argparse.SUPPRESS)  # one measurement, in its subprocess: options as JSON
    args = parser.parse_args()
    if args.measure:
        print(json.dumps(measure(json.loads(args.measure))))
        return
    with tempfile.TemporaryDirectory() as tmp:
        if args.set is None:
            args.set = render_set(Path(tmp))
        # Both at once, so that the machine's load at the time weighs on each alike.
        running = {args.baseline: start(checkout(args.baseline, Path(tmp)), args)} if args.baseline else {}
        running["this tree"] = start(ROOT, args)
        results = {name: finish(process) for name, process in running.items()}
    print(f"{args.participants} participants' paths through the paced soak's study (7 trials of 12-s clips), "
          f"one after another, in process; CPU of this process (median), SQLite; load average "
          f"{os.getloadavg()[0]:.1f}")
    report(results)


if __name__ == "__main__":
    main()
