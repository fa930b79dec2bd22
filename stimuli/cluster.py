"""Rendering a set's missing stimuli on a Dask distributed cluster (``render-set --scheduler tcp://HOST:8786``).

Each task renders one stimulus in a worker process. A worker process sets up its own
headless GL on its first task (EGL where that machine has an NVIDIA device, OSMesa
otherwise, as ``stimuli.gl`` chooses there) and keeps the stage for the clips after it,
rendering one clip at a time. By default workers see the same paths: they read the
inputs and write into OUT_DIR themselves. With ``send_files`` they need not: each input
file's bytes go to each worker once, and the finished files come back and are written here.
``distributed`` is imported only here, and only when a cluster is used.
"""
import atexit
import os
import shutil
import tempfile
import threading
from collections import Counter
from collections.abc import Callable
from dataclasses import replace
from pathlib import Path
from urllib.parse import urlsplit

from .clip import ClipSpec, Excerpt, RenderSettings
from .errors import InputError
from .stimulus import (
    PlannedStimulus,
    file_hash,
    finished,
    manifest_entry,
    new_stage,
    render_stimulus,
    renderer_fingerprint,
)

CONNECT_TIMEOUT_S = 30.0


class ClusterError(RuntimeError):
    """The cluster cannot render the set: no scheduler or workers, another renderer, or paths it doesn't share."""


_lock = threading.Lock()  # one clip at a time per worker process, whatever its thread count
_stage = None
_stage_key: tuple | None = None
_inputs_folder: Path | None = None


def _host(address: str) -> str:
    return urlsplit(address).hostname or address


def _stage_for(settings: RenderSettings, processes_on_host: int):
    """This process's stage for the settings' framing, made (after choosing llvmpipe's threads) on first use."""
    global _stage, _stage_key
    key = (settings.framing, settings.avatar)
    if _stage is None:
        # Like the local pool: the cores shared among this machine's render processes, unless the worker says.
        os.environ.setdefault("LP_NUM_THREADS", str(max(1, (os.cpu_count() or 1) // processes_on_host)))
    elif _stage_key != key:
        _stage.close()
        _stage = None
    if _stage is None:
        _stage, _stage_key = new_stage(settings), key
    return _stage


def _local_copies(inputs: dict[str, tuple[str, bytes]]) -> dict[str, str]:
    """Writes sent input files once per process under their content hash; original path -> local path."""
    global _inputs_folder
    if _inputs_folder is None:
        _inputs_folder = Path(tempfile.mkdtemp(prefix="stimuli-inputs-"))
        atexit.register(shutil.rmtree, _inputs_folder, True)
    local = {}
    for original, (name, data) in inputs.items():
        path = _inputs_folder / name
        if not path.exists():
            partial = path.with_name(f".partial-{name}")
            partial.write_bytes(data)
            os.replace(partial, path)
        local[original] = str(path)
    return local


def _moved(spec: ClipSpec, paths: dict[str, str]) -> ClipSpec:
    def side(excerpt: Excerpt | None) -> Excerpt | None:
        return None if excerpt is None else replace(excerpt, path=paths[excerpt.path])
    return replace(spec, left=side(spec.left), right=side(spec.right), audio=side(spec.audio))


def _render_task(spec: ClipSpec, settings: RenderSettings, out_dir: str | None, sid: str, label_stub: dict,
                 renderer: str, processes_per_host: dict[str, int],
                 inputs: dict[str, tuple[str, bytes]] | None) -> tuple[str, dict, dict[str, bytes] | None]:
    """Runs in a worker: renders one stimulus into OUT_DIR, or (``inputs`` sent) returns its files' bytes."""
    from distributed import get_worker
    address = get_worker().address
    if renderer_fingerprint() != renderer:
        raise ClusterError(f"worker {address} runs another renderer (fingerprint {renderer_fingerprint()}, this "
                           f"machine's {renderer}): every worker needs the same stimuli/ package")
    with _lock:
        stage = _stage_for(settings, processes_per_host.get(_host(address), 1))
        if inputs is None:
            return sid, render_stimulus(stage, spec, settings, Path(out_dir or "."), sid, label_stub), None
        local = _local_copies(inputs)
        originals = {path: original for original, path in local.items()}
        with tempfile.TemporaryDirectory(prefix="stimuli-out-") as out:
            try:
                sides = render_stimulus(stage, _moved(spec, local), settings, Path(out), sid, label_stub)
            except InputError as error:
                raise InputError(originals.get(error.path, error.path), error.problem, error.where) from None
            files = {path.relative_to(out).as_posix(): path.read_bytes()
                     for path in Path(out).rglob("*") if path.is_file()}
    return sid, sides, files


def _write_back(out_dir: Path, files: dict[str, bytes]) -> None:
    """Writes a stimulus's files into OUT_DIR, each whole, the contact .json (what marks it finished) last."""
    for name in sorted(files, key=lambda n: n.endswith(".json")):
        path = out_dir / name
        path.parent.mkdir(parents=True, exist_ok=True)
        partial = path.with_name(f".partial-{path.name}")
        partial.write_bytes(files[name])
        os.replace(partial, path)


def _absolute(spec: ClipSpec) -> dict[str, str]:
    return {e.path: os.path.abspath(e.path) for e in (spec.left, spec.right, spec.audio) if e is not None}


def _input_files(todo: list[PlannedStimulus]) -> dict[str, tuple[str, bytes]]:
    """Original path -> (name by content hash, bytes) of every file the stimuli read."""
    paths = {e.path for s in todo for e in (s.spec.left, s.spec.right, s.spec.audio) if e is not None}
    return {path: (file_hash(path)[:32] + Path(path).suffix.lower(), Path(path).read_bytes())
            for path in sorted(paths)}


def render_on_cluster(todo: list[PlannedStimulus], out_dir: Path, settings: RenderSettings, scheduler: str,
                      send_files: bool = False, progress: Callable[[int], object] | None = None) -> None:
    """Renders the planned stimuli on the cluster whose scheduler is at ``scheduler``, one task each.

    Raises ClusterError when the scheduler cannot be reached, no worker joins within
    ``CONNECT_TIMEOUT_S``, or (without ``send_files``) a worker's files don't appear in OUT_DIR
    here; the first failed stimulus's own error (e.g. an InputError) otherwise, after
    cancelling the rest.
    """
    from distributed import Client, as_completed
    try:
        client = Client(scheduler, timeout=CONNECT_TIMEOUT_S, set_as_default=False)
    except (OSError, TimeoutError, ValueError) as error:
        raise ClusterError(f"--scheduler {scheduler}: cannot connect ({error})") from None
    with client:
        try:
            client.wait_for_workers(1, timeout=CONNECT_TIMEOUT_S)
        except TimeoutError:
            raise ClusterError(f"--scheduler {scheduler}: no worker joined within {CONNECT_TIMEOUT_S:g} s "
                               "(start them with: dask worker " + scheduler + ")") from None
        processes_per_host = dict(Counter(_host(a) for a in client.scheduler_info(n_workers=-1)["workers"]))
        sent = None
        if send_files:
            files = _input_files(todo)
            scattered = client.scatter(list(files.values()), broadcast=False)
            sent = dict(zip(files, scattered, strict=True))
        if progress:
            progress(0)
        futures = []
        for s in todo:
            if sent is None:  # workers resolve paths in their own working folders
                spec, inputs, out = _moved(s.spec, _absolute(s.spec)), None, str(out_dir.resolve())
            else:
                spec, out = s.spec, None
                inputs = {e.path: sent[e.path] for e in (s.spec.left, s.spec.right, s.spec.audio) if e is not None}
            futures.append(client.submit(
                _render_task, spec, settings, out, s.id, manifest_entry(s.order, s.id, settings, None),
                renderer_fingerprint(), processes_per_host, inputs, pure=False))
        pending = set(futures)
        done = as_completed(futures, loop=client.loop)
        futures.clear()
        try:
            for future in done:
                sid, _, files = future.result()
                pending.discard(future)
                future.release()  # so that the workers let go of the returned files
                if files is not None:
                    _write_back(out_dir, files)
                elif not finished(out_dir, sid, settings):
                    raise ClusterError(f"a worker rendered stimulus {sid}, but its files are not in {out_dir} on "
                                       "this machine: workers need the same paths, or give --send-files")
                if progress:
                    progress(1)
        except BaseException:
            client.cancel(list(pending))
            raise
