"""Run many :class:`~.scenarios.RunSpec` in parallel, resumably, with a progress bar on stderr.

Each worker process builds its own World. A run writes ``seed_<k>.csv`` and then ``seed_<k>.json``,
each to a temporary file moved into place with ``os.replace``: a run is complete when its JSON
exists, holds the same config and duration and the digest of the CSV beside it, and a re-run
skips it. Ctrl-C stops the workers;
every run finished before it stays on disk. A worker process that dies (killed, or ended inside
PyBullet) fails the runs it had not finished, instead of leaving the others waiting for them.
"""
import hashlib
import json
import multiprocessing
import os
import signal
import sys
import time
from collections import Counter
from concurrent.futures import ProcessPoolExecutor, as_completed
from concurrent.futures.process import BrokenProcessPool
from pathlib import Path

import numpy as np

from ..core.config import from_flat
from .closed_loop import COLUMNS, ClosedLoop
from .metrics import Trajectory, compute_metrics
from .scenarios import GRAPH_ONLY_KEYS

CSV_FORMAT = '%.7g'
GIF_FRAME_PERIOD = 1.0        # s of simulated time between GIF frames
GIF_FRAME_MS = 100            # ms per GIF frame (10x faster than real time)
GIF_SIZE = (240, 180)
GIF_MAX_BYTES = 5_000_000
WORKER_DIED = ('not finished: a worker process died (it was killed, or PyBullet ended it); '
               'the finished runs are kept, re-run to resume')


def _atomic_write(path, write):
    """Write ``path`` through ``write(file)`` on a temporary sibling, then os.replace it into place."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f'.{path.name}.tmp{os.getpid()}')
    try:
        with open(tmp, 'wb') as f:
            write(f)
        os.replace(tmp, path)
    finally:
        if tmp.exists():
            tmp.unlink()


def write_csv(path, array):
    """The recording as CSV: header exactly :data:`COLUMNS`, one row per control step."""
    _atomic_write(path, lambda f: np.savetxt(f, array, fmt=CSV_FORMAT, delimiter=',',
                                             header=','.join(COLUMNS), comments=''))


def write_json(path, doc):
    _atomic_write(path, lambda f: f.write((json.dumps(doc, indent=1, sort_keys=False) + '\n').encode()))


def read_csv(path):
    """(header tuple, (n, columns) array) of a run CSV; the header must be exactly :data:`COLUMNS`."""
    with open(path) as f:
        header = tuple(f.readline().strip().split(','))
    if header != COLUMNS:
        raise ValueError(f'{path}: header is not the run-record columns')
    return header, np.loadtxt(path, delimiter=',', skiprows=1, ndmin=2).reshape(-1, len(COLUMNS))


def paths(out, spec):
    base = Path(out) / spec.relpath
    return base.with_suffix('.csv'), base.with_suffix('.json'), base.with_suffix('.gif')


def csv_digest(path):
    """SHA-256 of a run CSV's bytes (hex), as its JSON records it."""
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


def csv_intact(csv_path, doc):
    """Whether ``csv_path`` is the CSV the JSON document ``doc`` was written with: its digest, or for
    a JSON written before digests were recorded, one line per recorded step after the header."""
    try:
        if 'csv_sha256' in doc:
            return csv_digest(csv_path) == doc['csv_sha256']
        data = Path(csv_path).read_bytes()
    except OSError:
        return False
    return data.endswith(b'\n') and data.count(b'\n') == doc.get('steps', -1) + 1


def is_complete(out, spec, gif=False):
    """True if the run's JSON has this config and duration and its CSV is the one it was written
    with (and the GIF exists if asked): a truncated or edited CSV is run again."""
    csv_path, _, gif_path = paths(out, spec)
    if gif and not gif_path.is_file():
        return False
    doc = _finished_doc(out, spec)
    return doc is not None and not differences(doc, spec) and csv_intact(csv_path, doc)


def _finished_doc(out, spec):
    """The JSON document of the finished run at ``spec``'s path, or None."""
    try:
        return json.loads(paths(out, spec)[1].read_text())
    except (OSError, ValueError):
        return None


# Config keys that do not change what a run computes: whether a window showed it, and the ROS
# graph's own keys (cpu_idle_poll came after runs made without it: it must not orphan them).
NOT_RUN_IDENTITY = ('gui', *GRAPH_ONLY_KEYS)


def _identity(config):
    """The config as far as it makes a run what it is."""
    return {k: v for k, v in (config or {}).items() if k not in NOT_RUN_IDENTITY}


def differences(doc, spec):
    """What a finished run's JSON ``doc`` differs in from ``spec``: 'duration' and config keys
    (not those of NOT_RUN_IDENTITY)."""
    old, new = _identity(doc.get('config')), _identity(spec.config)
    keys = sorted(k for k in set(old) | set(new) if old.get(k) != new.get(k))
    return (['duration'] if doc.get('duration') != spec.duration else []) + keys


def conflicts(specs, out):
    """``(relpath, differences)`` of the finished runs at the specs' paths made with something else."""
    found = []
    for spec in specs:
        doc = _finished_doc(out, spec)
        diff = differences(doc, spec) if doc is not None else []
        if diff:
            found.append((spec.relpath, diff))
    return found


def _variant(duration, config):
    """What the runs of one scenario x mechanism share to be summarised together: the duration and
    the config apart from the seed."""
    return duration, json.dumps({k: v for k, v in _identity(config).items() if k != 'seed'}, sort_keys=True)


def select_runs(docs, specs):
    """Split finished runs (sorted by seed within a group, as :func:`load_runs` gives them) into
    (summarised, left out). Each scenario x mechanism is summarised over the runs of one duration and
    config (any seed): the specs' where ``specs`` ran that group, else the one most of its runs
    share (on a tie, the lowest seed's)."""
    groups = {}
    for doc in docs:
        groups.setdefault((doc['scenario'], doc['mechanism']), []).append(_variant(doc.get('duration'), doc.get('config')))
    reference = {key: Counter(variants).most_common(1)[0][0] for key, variants in groups.items()}
    reference.update({(s.scenario, s.mechanism): _variant(s.duration, s.config) for s in specs})
    kept, left = [], []
    for doc in docs:
        same = _variant(doc.get('duration'), doc.get('config')) == reference[(doc['scenario'], doc['mechanism'])]
        (kept if same else left).append(doc)
    return kept, left


def save_gif(path, frames):
    """Frames (uint8 (h, w, 3)) as an animated GIF of at most GIF_MAX_BYTES, dropping frames if needed."""
    from PIL import Image
    step = 1
    while True:
        images = [Image.fromarray(f).quantize(colors=64) for f in frames[::step]]
        def write(f, images=images):
            images[0].save(f, format='GIF', save_all=True, append_images=images[1:],
                           duration=GIF_FRAME_MS * step, loop=0, optimize=True)
        _atomic_write(path, write)
        if path.stat().st_size <= GIF_MAX_BYTES or len(images) <= 2:
            return
        step *= 2


def _frame_grabber(loop, frames):
    """An ``on_step`` callback that appends a GIF frame to ``frames`` every GIF_FRAME_PERIOD s of
    sim time; the frame of the start is appended now."""
    every = max(1, int(round(GIF_FRAME_PERIOD / loop.config.control_period)))
    frames.append(loop.world.render(*GIF_SIZE))

    def on_step(obs, _out):
        if (obs.step + 1) % every == 0:
            frames.append(loop.world.render(*GIF_SIZE))
    return on_step


def execute(spec, out, gif=False):
    """Run one spec in this process and write its CSV, JSON (and GIF); returns its JSON document."""
    start = time.perf_counter()
    loop = ClosedLoop(from_flat(spec.config))
    frames = []
    on_step = _frame_grabber(loop, frames) if gif else None
    try:
        recording = loop.run(spec.duration, on_step=on_step)
    finally:
        loop.close()
    traj = Trajectory.from_recording(recording, spec.damage_at)
    doc = {
        'scenario': spec.scenario, 'mechanism': spec.mechanism, 'seed': spec.seed,
        'duration': spec.duration, 'damage_at': spec.damage_at, 'damaged_legs': list(spec.damaged_legs),
        'steps': len(recording.rows), 'mass': recording.mass,
        'metrics': compute_metrics(traj),
        'wall_time': time.perf_counter() - start,
        'config': spec.config,
    }
    csv_path, json_path, gif_path = paths(out, spec)
    json_path.unlink(missing_ok=True)   # a stale JSON must not vouch for the new CSV
    if gif:
        save_gif(gif_path, frames)
    write_csv(csv_path, traj.data)
    doc['csv_sha256'] = csv_digest(csv_path)
    write_json(json_path, doc)          # last: the JSON marks the run complete
    return doc


def _worker(args):
    """(spec, its JSON document, None), or (spec, None, the error) if the run raised: one failing
    run must not take the others down."""
    spec, out, gif = args
    try:
        return spec, execute(spec, out, gif), None
    except Exception as exc:       # noqa: BLE001 (reported with the run's name, the others go on)
        return spec, None, f'{type(exc).__name__}: {exc}'


def _ignore_sigint():
    signal.signal(signal.SIGINT, signal.SIG_IGN)


class Progress:
    """A one-line progress bar with ETA on a stream (stderr); plain lines when it is not a terminal."""

    def __init__(self, total, stream=None, width=30):
        self.total, self.done, self.width = total, 0, width
        self.stream = stream if stream is not None else sys.stderr
        self.start = time.perf_counter()
        self.tty = hasattr(self.stream, 'isatty') and self.stream.isatty()

    @staticmethod
    def _clock(seconds):
        seconds = int(round(seconds))
        return f'{seconds // 3600}:{seconds // 60 % 60:02d}:{seconds % 60:02d}'

    def update(self, label=''):
        """One more run done."""
        self.done += 1
        self.draw(label)

    def draw(self, label=''):
        """Show the bar (from the start: a 0/N line with no ETA until a run has finished)."""
        elapsed = time.perf_counter() - self.start
        eta = self._clock(elapsed / self.done * (self.total - self.done)) if self.done else '-:--:--'
        filled = int(self.width * self.done / max(self.total, 1))
        line = (f'[{"#" * filled}{"." * (self.width - filled)}] {self.done}/{self.total} runs  '
                f'elapsed {self._clock(elapsed)}  ETA {eta}  {label}')
        self.stream.write(('\r' + line + '\x1b[K') if self.tty else line + '\n')
        if self.tty and self.done == self.total:
            self.stream.write('\n')
        self.stream.flush()


def run_specs(specs, out, jobs=None, gif_spec=None, progress=True):
    """Run every spec that is not complete under ``out``; returns (number run, number skipped,
    ``[(relpath, error)]`` of the runs that raised, which write nothing).

    ``jobs`` worker processes (default: all cores; 1 runs in this process). KeyboardInterrupt
    terminates the workers and propagates; finished runs are kept, partial files removed.
    """
    todo = [s for s in specs if not is_complete(out, s, gif=s == gif_spec)]
    skipped = len(specs) - len(todo)
    if progress and skipped:
        print(f'skipping {skipped} finished run(s) under {out}', file=sys.stderr)
    if not todo:
        return 0, skipped, []
    jobs = max(1, min(jobs or os.cpu_count() or 1, len(todo)))
    bar = Progress(len(todo), stream=None if progress else open(os.devnull, 'w'))
    bar.draw(f'{jobs} worker(s)')
    tasks = [(s, str(out), s == gif_spec) for s in todo]
    failed = []

    def done(spec, doc, error):
        if error is None:
            bar.update(f'{spec.relpath} ({doc["wall_time"]:.1f} s)')
            return
        failed.append((spec.relpath, error))
        print(f'\nrun {spec.relpath} failed: {error}', file=sys.stderr)
        bar.update(f'{spec.relpath} (FAILED)')

    if jobs == 1:
        try:
            for task in tasks:
                done(*_worker(task))
        finally:
            _remove_partial(out)
        return len(todo) - len(failed), skipped, failed
    pool = ProcessPoolExecutor(jobs, mp_context=multiprocessing.get_context('spawn'), initializer=_ignore_sigint)
    try:
        futures = {pool.submit(_worker, task): task[0] for task in tasks}
        for future in as_completed(futures):
            try:
                done(*future.result())
            except BrokenProcessPool:
                done(futures[future], None, WORKER_DIED)
    except BaseException:
        for child in multiprocessing.active_children():   # the workers (they ignore SIGINT)
            child.terminate()
        raise
    finally:
        pool.shutdown(wait=True, cancel_futures=True)
        _remove_partial(out)
    return len(todo) - len(failed), skipped, failed


def _remove_partial(out):
    """Delete temporary files left by terminated workers."""
    for tmp in Path(out).rglob('.*.tmp*'):
        try:
            tmp.unlink()
        except OSError:
            pass


def load_runs(out):
    """Every finished run's JSON document under ``out`` whose CSV is there and intact (sorted by
    scenario, mechanism, seed)."""
    docs = []
    for path in sorted(Path(out).rglob('seed_*.json')):
        try:
            doc = json.loads(path.read_text())
        except (OSError, ValueError):
            continue
        csv_path = path.with_suffix('.csv')
        if {'scenario', 'mechanism', 'seed', 'metrics'} <= set(doc) and csv_intact(csv_path, doc):  # as is_complete
            doc['_csv'] = str(csv_path)
            docs.append(doc)
    return sorted(docs, key=lambda d: (d['scenario'], d['mechanism'], d['seed']))
