"""The experiment CLI end to end on short runs: outputs and their columns, resume, determinism, bad input."""
import json
import multiprocessing
import os
import signal
import subprocess
import sys
import threading
import time

import numpy as np
import pytest

from graph_harness import NEEDS_LIBX11

from hexapod_hormone.core.config import load_config
from hexapod_hormone.core.legs import LEGS
from hexapod_hormone.experiments import runner
from hexapod_hormone.experiments.cli import main
from hexapod_hormone.experiments.closed_loop import COLUMNS
from hexapod_hormone.experiments.metrics import METRICS
from hexapod_hormone.experiments.report import markdown_tables, summarise_runs
from hexapod_hormone.experiments.scenarios import NAME_MAX, NOISE, build_runs

SHORT = ['--duration', '3', '--damage-at', '1.5', '--repeats', '1', '--jobs', '1']


@pytest.fixture(scope='module')
def all_short(tmp_path_factory):
    """``all`` for every mechanism, one 3 s repeat each, damage at 1.5 s."""
    out = tmp_path_factory.mktemp('all')
    assert main(['all', *SHORT, '--out', str(out)]) == 0
    return out


def csv_header(path):
    with open(path) as f:
        return f.readline().strip().split(',')


@pytest.mark.parametrize('scenario', ['walk', 'damage_r2l3', 'damage_r2r3l3'])
@pytest.mark.parametrize('mechanism', ['ahm', 'iahm', 'tripod'])
def test_every_scenario_and_mechanism_writes_csv_and_json(all_short, scenario, mechanism):
    base = all_short / scenario / mechanism
    assert csv_header(base / 'seed_0.csv') == list(COLUMNS)
    _, data = runner.read_csv(base / 'seed_0.csv')
    assert data.shape == (30, len(COLUMNS))                      # 3 s at the 0.1 s control rate
    assert np.allclose(np.diff(data[:, 0]), 0.1)
    doc = json.loads((base / 'seed_0.json').read_text())
    assert doc['config'] == load_config(None, {**NOISE, 'mechanism': mechanism, 'seed': 0,
                                               'damage.schedule': doc['config']['damage.schedule']}).to_flat()
    assert doc['config']['sim.motor_noise_rad'] == NOISE['sim.motor_noise_rad']
    assert doc['metrics']['falls'] == 0 and doc['metrics']['com_height_mean'] == pytest.approx(3.8, abs=0.4)
    if mechanism == 'tripod':
        assert doc['metrics']['distance_x'] > 0.02   # the fixed tripod walks forward from the first step
        mi = data[:, [COLUMNS.index(f'MI_{leg}') for leg in LEGS]]
        assert (mi == doc['config']['tripod.frequency_input']).all()   # constant MI on every leg: no hormone
        assert (data[:, COLUMNS.index('H_R')] == 0).all()
    damaged = scenario != 'walk'
    assert set(doc['metrics']) == {m.name for m in METRICS if damaged or not m.after_damage}
    enabled = data[:, [COLUMNS.index(f'enabled_{leg}') for leg in ('L3', 'R2', 'R3')]]
    if damaged:
        assert doc['config']['damage.schedule'] == ('1.5:L3,R2' if scenario == 'damage_r2l3' else '1.5:L3,R2,R3')
        hit = 2 if scenario == 'damage_r2l3' else 3               # L3, R2 (and R3) from 1.5 s on
        assert enabled[data[:, 0] >= 1.5, :hit].max() == 0 and enabled[data[:, 0] < 1.5].min() == 1
        assert hit == 3 or enabled[:, 2].min() == 1               # R3 stays enabled under R2+L3
    else:
        assert doc['config']['damage.schedule'] == '' and enabled.min() == 1


def test_summary_report_and_figures_are_written(all_short):
    summary = json.loads((all_short / 'summary.json').read_text())
    walk = summary['scenarios']['walk']
    assert set(summary['scenarios']) == {'walk', 'damage_r2l3', 'damage_r2r3l3'}
    assert walk['iahm']['paper']['distance_x'] == {'mean': 7.74, 'sd': 0.24}
    assert walk['ahm']['metrics']['distance_x']['n'] == 1
    report = (all_short / 'report.md').read_text()
    assert '2.34 ± 0.01' in report and 'sim.motor_noise_rad' in report and 'adaptation time' in report
    assert '| paper ahm (300 s runs) |' in report          # these runs are 3 s long
    cot = next(line for line in report.splitlines() if line.startswith('| cost of transport (`'))
    assert cot.count(' | ') == 2 and '\\|tau*omega\\|' in cot                # one cell, its | escaped
    for name in ('bars', 'gait_walk', 'paths_damage_r2l3', 'hormone_damage_r2r3l3'):
        assert (all_short / 'figures' / f'{name}.png').stat().st_size > 1000


def test_rerun_skips_finished_runs_and_redoes_a_missing_one(all_short, capsys):
    csv = all_short / 'walk' / 'iahm' / 'seed_0.csv'
    before = csv.stat().st_mtime_ns
    (all_short / 'walk' / 'ahm' / 'seed_0.json').unlink()
    assert main(['all', *SHORT, '--out', str(all_short), '--no-figures']) == 0
    assert '1 run(s) done, 8 skipped' in capsys.readouterr().err
    assert csv.stat().st_mtime_ns == before
    assert (all_short / 'walk' / 'ahm' / 'seed_0.json').is_file()


@pytest.mark.parametrize('damage', [
    lambda b: b[:len(b) // 2],                                    # cut mid-row (an interrupted copy)
    lambda b: b[:b.index(b'\n', len(b) // 2) + 1],                 # cut at a row's end
    lambda b: b.replace(b'0.1,', b'0.2,', 1),                      # edited
])
def test_a_damaged_csv_is_not_taken_for_finished_and_is_run_again(tmp_path, capsys, damage):
    args = ['walk', '--mechanism', 'ahm', '--duration', '2', '--repeats', '2', '--jobs', '1', '--out', str(tmp_path)]
    assert main(args) == 0
    csv = tmp_path / 'walk' / 'ahm' / 'seed_0.csv'
    good = csv.read_bytes()
    csv.write_bytes(damage(good))
    assert [d['seed'] for d in runner.load_runs(tmp_path)] == [1]      # the summary leaves it out
    assert main(args) == 0                                            # figures drawn: no traceback
    assert '1 run(s) done, 1 skipped' in capsys.readouterr().err
    assert csv.read_bytes() == good


def test_a_run_json_without_a_digest_is_checked_by_its_row_count(tmp_path):
    args = ['walk', '--mechanism', 'ahm', '--duration', '1', '--repeats', '1', '--jobs', '1', '--no-figures',
            '--out', str(tmp_path)]
    assert main(args) == 0
    spec = build_runs('walk', ['ahm'], 1, 1.0)[0]
    csv, path, _ = runner.paths(tmp_path, spec)
    doc = json.loads(path.read_text())
    del doc['csv_sha256']                                             # as written before digests
    path.write_text(json.dumps(doc))
    assert runner.is_complete(tmp_path, spec)
    csv.write_bytes(csv.read_bytes().rsplit(b'\n', 2)[0] + b'\n')       # one row short
    assert not runner.is_complete(tmp_path, spec)


def test_a_changed_config_is_not_taken_for_finished(tmp_path):
    args = ['walk', '--mechanism', 'iahm', '--duration', '1', '--repeats', '1', '--jobs', '1', '--no-figures',
            '--out', str(tmp_path)]
    assert main(args) == 0
    spec = build_runs('walk', ['iahm'], 1, 1.0)[0]
    assert runner.is_complete(tmp_path, spec)
    changed = build_runs('walk', ['iahm'], 1, 1.0, assignments=['hormone.gamma=0.001'])[0]
    assert not runner.is_complete(tmp_path, changed)
    assert not runner.is_complete(tmp_path, build_runs('walk', ['iahm'], 1, 2.0)[0])


def test_same_seed_twice_gives_identical_csv_and_another_seed_does_not(tmp_path):
    args = ['walk', '--mechanism', 'iahm', '--duration', '2', '--repeats', '1', '--jobs', '1', '--no-figures']
    for name, seed in (('a', '3'), ('b', '3'), ('c', '4')):
        assert main([*args, '--seed', seed, '--out', str(tmp_path / name)]) == 0
    a = (tmp_path / 'a' / 'walk' / 'iahm' / 'seed_3.csv').read_bytes()
    assert a == (tmp_path / 'b' / 'walk' / 'iahm' / 'seed_3.csv').read_bytes()
    assert a != (tmp_path / 'c' / 'walk' / 'iahm' / 'seed_4.csv').read_bytes()


def test_parallel_workers_write_the_same_runs_as_one_process(tmp_path):
    args = ['damage', '--mechanism', 'ahm', '--duration', '2', '--damage-at', '1', '--repeats', '1',
            '--no-figures']
    assert main([*args, '--jobs', '1', '--out', str(tmp_path / 'serial')]) == 0
    assert main([*args, '--jobs', '2', '--out', str(tmp_path / 'parallel')]) == 0
    for case in ('damage_r2l3', 'damage_r2r3l3'):
        rel = f'{case}/ahm/seed_0.csv'
        assert (tmp_path / 'serial' / rel).read_bytes() == (tmp_path / 'parallel' / rel).read_bytes()


def test_sweep_writes_one_directory_per_grid_point(tmp_path):
    assert main(['sweep', '--set', 'hormone.decay_convention=clearance,retention', '--set', 'hormone.gamma=0.005',
                 '--mechanism', 'iahm', '--duration', '1', '--repeats', '1', '--jobs', '1', '--no-figures',
                 '--out', str(tmp_path)]) == 0
    points = sorted(p.name for p in (tmp_path / 'sweep' / 'walk').iterdir())
    assert points == ['hormone.decay_convention=clearance+hormone.gamma=0.005',
                      'hormone.decay_convention=retention+hormone.gamma=0.005']
    doc = json.loads((tmp_path / 'sweep' / 'walk' / points[1] / 'iahm' / 'seed_0.json').read_text())
    assert doc['config']['hormone.decay_convention'] == 'retention' and doc['config']['hormone.gamma'] == 0.005
    assert set(json.loads((tmp_path / 'summary.json').read_text())['scenarios']) == {
        f'sweep/walk/{p}' for p in points}


def test_interrupt_keeps_finished_runs_and_no_partial_files(tmp_path, monkeypatch, capsys):
    calls = []
    original = runner.execute

    def execute_then_interrupt(spec, out, gif=False):
        calls.append(spec)
        if len(calls) == 2:
            raise KeyboardInterrupt
        return original(spec, out, gif)

    monkeypatch.setattr(runner, 'execute', execute_then_interrupt)
    args = ['walk', '--mechanism', 'tripod', '--duration', '1', '--repeats', '3', '--jobs', '1', '--out', str(tmp_path)]
    assert main(args) == 130
    assert 'interrupted' in capsys.readouterr().err
    assert sorted(p.name for p in (tmp_path / 'walk' / 'tripod').iterdir()) == ['seed_0.csv', 'seed_0.json']
    assert not list(tmp_path.rglob('.*tmp*'))


def test_ctrl_c_with_workers_keeps_every_finished_run_and_leaves_no_worker_or_partial_file(tmp_path):
    """A real SIGINT to the command (a terminal's Ctrl-C reaches its whole process group) while two
    worker processes run: exit 130, no worker left, no temporary file, every run on disk intact, and
    the re-run does the rest."""
    out = tmp_path / 'out'
    args = [sys.executable, '-m', 'hexapod_hormone.experiments', 'walk', '--mechanism', 'ahm', '--repeats', '3',
            '--duration', '40', '--jobs', '2', '--no-figures', '--out', str(out)]   # about 3 s per run
    proc = subprocess.Popen(args, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, start_new_session=True)
    deadline = time.monotonic() + 120
    while not list(out.rglob('seed_*.json')) and time.monotonic() < deadline:
        time.sleep(0.02)
    assert proc.poll() is None, proc.communicate()[0]                    # interrupted mid-way, not at the end
    os.killpg(proc.pid, signal.SIGINT)
    stopped = time.monotonic()
    output, _ = proc.communicate(timeout=60)
    assert proc.returncode == 130 and 'interrupted' in output, output
    assert time.monotonic() - stopped < 2.0        # the running runs are ended, not waited for
    def group():
        return subprocess.run(['pgrep', '-g', str(proc.pid)], capture_output=True, text=True).stdout.split()
    deadline = time.monotonic() + 5          # multiprocessing's resource tracker ends once its pipe closes
    while group() and time.monotonic() < deadline:
        time.sleep(0.05)
    assert not group(), group()                                          # no worker runs on
    assert not list(out.rglob('.*tmp*'))
    finished = sorted(p.stem for p in out.rglob('seed_*.json'))
    assert 1 <= len(finished) < 3
    specs = build_runs('walk', ['ahm'], 3, 40.0)
    assert [runner.is_complete(out, s) for s in specs].count(True) == len(finished)   # each one intact
    assert main(args[3:]) == 0
    assert sorted(p.stem for p in out.rglob('seed_*.json')) == [f'seed_{k}' for k in range(3)]


def test_gif_of_one_run_is_written_and_small(tmp_path):
    assert main(['damage', '--mechanism', 'iahm', '--duration', '3', '--damage-at', '1', '--repeats', '1',
                 '--jobs', '1', '--gif', '--no-figures', '--out', str(tmp_path)]) == 0
    gifs = list(tmp_path.rglob('*.gif'))
    assert len(gifs) == 1 and gifs[0].stat().st_size <= runner.GIF_MAX_BYTES
    from PIL import Image
    with Image.open(gifs[0]) as image:
        assert image.format == 'GIF' and image.n_frames == 4          # t = 0 and one frame per second


@pytest.mark.parametrize('args, message', [
    (['jump'], 'invalid choice'),
    (['damage', '--duration', '3', '--damage-at', '2.95'], 'at most 2.9 s, the last recorded step of 3 s'),
    (['damage', '--duration', '1.24', '--damage-at', '1.14'], 'at most 1.1 s'),   # 12 steps: last t = 1.1
    (['damage', '--duration', '2', '--damage-at', '1.8', '--set', 'control_period=0.5'], 'at most 1.5 s'),
    (['walk', '--duration', '0.04'], 'shorter than two control steps (0.2 s)'),
    (['walk', '--duration', '0.1'], 'shorter than two control steps (0.2 s)'),   # one row: no speed, no figure
    (['walk', '--duration', 'inf'], 'positive, finite'),
    (['walk', '--duration', 'nan'], 'positive, finite'),
    (['walk', '--duration', '1e308'], 'more than 1e+07 control steps of 0.1 s'),
    (['sweep', '--set', 'hormone.alpha=0.1,0.10'], 'value 0.1 given twice'),
    (['walk', '--mechanism', 'hexapod'], 'unknown mechanism'),
    (['walk', '--set', 'hormone.nope=1'], 'unknown config key'),
    (['walk', '--set', 'hormone.gamma=abc'], 'not a valid float'),
    (['walk', '--set', 'hormone.gamma=0.1,0.2'], 'sweep'),
    (['walk', '--duration', '-5'], 'positive'),
    (['damage', '--duration', '60', '--damage-at', '90'], 'inside the run'),
    (['sweep', '--scenario', 'walk'], 'at least one --set'),
    (['walk', '--repeats', '0'], 'at least 1'),
    (['walk', '--jobs', '0'], 'at least 1'),
    (['walk', '--duration', '3', '--damage-at', '-5'], 'walk has no damage'),            # would be ignored
    (['sweep', '--set', 'hormone.gamma=0.001', '--damage-at', '1'], 'sweep --scenario walk has no damage'),
    (['damage', '--duration', '3', '--damage-at', 'nan'], '--damage-at nan s must be inside the run'),
    (['damage', '--duration', '3', '--damage-at', '-1'], '--damage-at -1 s must be inside the run'),   # not schedule text
    (['walk', '--set', 'cpu_idle_poll=always'], '--set cpu_idle_poll: only the ROS graph uses it'),
    (['sweep', '--set', 'timing=lockstep,realtime'], '--set timing: only the ROS graph uses it'),
])
def test_bad_input_exits_2_with_a_message_and_writes_nothing(tmp_path, capsys, args, message):
    out = tmp_path / 'out'
    assert main([*args, '--out', str(out)]) == 2
    assert message in capsys.readouterr().err
    assert not out.exists()


def test_a_finished_run_of_another_config_is_kept_unless_overwrite(tmp_path, capsys):
    args = ['walk', '--mechanism', 'iahm', '--repeats', '2', '--jobs', '1', '--no-figures', '--out', str(tmp_path)]
    assert main([*args, '--duration', '1']) == 0
    csv = tmp_path / 'walk' / 'iahm' / 'seed_0.csv'
    before = csv.read_bytes()
    capsys.readouterr()
    assert main([*args[:3], '--repeats', '1', *args[5:], '--duration', '2']) == 2
    assert 'made with another duration or config (e.g. walk/iahm/seed_0: duration)' in capsys.readouterr().err
    assert csv.read_bytes() == before
    assert main([*args[:3], '--repeats', '1', *args[5:], '--duration', '2', '--overwrite']) == 0
    assert len(csv.read_text().splitlines()) == 1 + 20
    # seed 1 still holds the 1 s run: kept on disk, left out of the summary of the 2 s runs
    assert 'left out of the summary: 1 run(s)' in capsys.readouterr().err
    walk = json.loads((tmp_path / 'summary.json').read_text())['scenarios']['walk']['iahm']
    assert walk['seeds'] == [0] and walk['durations'] == [2.0]
    assert (tmp_path / 'walk' / 'iahm' / 'seed_1.json').is_file()


@pytest.mark.parametrize('key,value', [('cpu_idle_poll', None), ('gui', True), ('timing', 'realtime')])
def test_a_finished_run_is_the_same_run_whatever_its_graph_only_or_window_keys(tmp_path, capsys, key, value):
    """A run made before a graph-only key existed (None: its JSON lacks it), or with another gui or
    timing, computed the same trajectory: it is skipped and summarised, not called another config."""
    args = ['walk', '--mechanism', 'iahm', '--repeats', '1', '--jobs', '1', '--no-figures', '--duration', '1',
            '--out', str(tmp_path)]
    assert main(args) == 0
    doc_path = tmp_path / 'walk' / 'iahm' / 'seed_0.json'
    doc = json.loads(doc_path.read_text())
    if value is None:
        del doc['config'][key]
    else:
        doc['config'][key] = value
    doc_path.write_text(json.dumps(doc))
    capsys.readouterr()
    assert main(args) == 0
    err = capsys.readouterr().err
    assert '0 run(s) done, 1 skipped' in err and 'left out' not in err
    assert json.loads((tmp_path / 'summary.json').read_text())['scenarios']['walk']['iahm']['seeds'] == [0]


def test_a_failing_run_is_reported_and_the_others_finish(tmp_path, monkeypatch, capsys):
    original = runner.execute

    def execute(spec, out, gif=False):
        if spec.scenario == 'damage_r2l3':
            raise RuntimeError('physics exploded')
        return original(spec, out, gif)
    monkeypatch.setattr(runner, 'execute', execute)
    args = ['damage', '--mechanism', 'iahm', '--duration', '1', '--damage-at', '0.5', '--repeats', '1',
            '--jobs', '1', '--no-figures', '--out', str(tmp_path)]
    assert main(args) == 1
    err = capsys.readouterr().err
    assert 'run damage_r2l3/iahm/seed_0 failed: RuntimeError: physics exploded' in err
    assert '1 run(s) done, 0 skipped' in err and '1 run(s) failed and wrote nothing' in err
    assert (tmp_path / 'damage_r2r3l3' / 'iahm' / 'seed_0.json').is_file()
    assert not (tmp_path / 'damage_r2l3' / 'iahm' / 'seed_0.json').exists()
    assert set(json.loads((tmp_path / 'summary.json').read_text())['scenarios']) == {'damage_r2r3l3'}


def test_out_that_cannot_be_created_is_refused_before_any_run(tmp_path, capsys):
    (tmp_path / 'afile').write_text('')
    out = tmp_path / 'afile' / 'sub'
    assert main(['walk', '--mechanism', 'iahm', '--duration', '1', '--repeats', '1', '--out', str(out)]) == 2
    assert 'cannot create --out' in capsys.readouterr().err


def test_module_entry_point_runs_and_reports_bad_input(tmp_path):
    ok = subprocess.run([sys.executable, '-m', 'hexapod_hormone.experiments', '--help'], capture_output=True, text=True)
    assert ok.returncode == 0 and 'sweep' in ok.stdout
    bad = subprocess.run([sys.executable, '-m', 'hexapod_hormone.experiments', 'damage', '--duration', '3',
                          '--out', str(tmp_path / 'x')], capture_output=True, text=True)
    assert bad.returncode == 2 and 'damage-at' in bad.stderr and not (tmp_path / 'x').exists()


def test_an_empty_out_is_refused_rather_than_taken_for_the_current_directory(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert main(['walk', '--mechanism', 'iahm', '--duration', '1', '--repeats', '1', '--out', '']) == 2
    assert '--out: must not be empty' in capsys.readouterr().err
    assert not list(tmp_path.iterdir())


@pytest.mark.parametrize('display,message', [(None, 'DISPLAY is not set'),
                                             pytest.param(':87', 'cannot connect to the X display DISPLAY=:87',
                                                          marks=NEEDS_LIBX11)])
def test_gui_without_a_display_is_refused_before_anything_is_written(tmp_path, capsys, monkeypatch, display,
                                                                     message):
    """PyBullet would end the worker process ("cannot connect to X server") instead of raising. No X
    server listens on :87 here."""
    monkeypatch.delenv('DISPLAY', raising=False)
    if display:
        monkeypatch.setenv('DISPLAY', display)
    out = tmp_path / 'out'
    assert main(['walk', '--mechanism', 'iahm', '--duration', '1', '--set', 'gui=true', '--out', str(out)]) == 2
    assert message in capsys.readouterr().err
    assert not out.exists()


def test_a_sweep_point_too_long_for_a_file_name_is_refused(tmp_path, capsys):
    flat = load_config().to_flat()
    keys = [k for k, v in flat.items() if isinstance(v, float) and k.startswith(('hormone.', 'cpg.', 'sim.'))]
    sets, length = [], 0
    for key in keys:
        sets += ['--set', f'{key}={flat[key]}']
        length += len(f'{key}={flat[key]}') + 1
        if length > NAME_MAX:
            break
    assert length > NAME_MAX
    out = tmp_path / 'out'
    assert main(['sweep', *sets, '--duration', '1', '--out', str(out)]) == 2
    assert 'over the 255 a file name may have' in capsys.readouterr().err
    assert not out.exists()


def test_a_sweep_point_is_the_same_directory_whatever_the_order_of_its_keys():
    one = build_runs('sweep', ('ahm',), 1, 1.0, assignments=['hormone.gamma=0.001', 'hormone.window=10'])
    two = build_runs('sweep', ('ahm',), 1, 1.0, assignments=['hormone.window=10', 'hormone.gamma=0.001'])
    assert [s.relpath for s in one] == [s.relpath for s in two] == [
        'sweep/walk/hormone.gamma=0.001+hormone.window=10/ahm/seed_0']


def _doc(seed, duration=2.0, mechanism='ahm', scenario='walk', **config):
    return {'scenario': scenario, 'mechanism': mechanism, 'seed': seed, 'duration': duration, 'damage_at': None,
            'metrics': {}, 'config': {'seed': seed, 'hormone.gamma': 0.0005, **config}}


@pytest.mark.parametrize('docs, kept_seeds', [
    ([_doc(0), _doc(1, duration=3.0), _doc(2, duration=3.0)], [1, 2]),            # most runs' duration
    ([_doc(0), _doc(1, **{'hormone.gamma': 0.1}), _doc(2)], [0, 2]),               # most runs' config
    ([_doc(0, **{'hormone.gamma': 0.1}), _doc(1)], [0]),                           # a tie: the lowest seed's
    ([_doc(0), _doc(1)], [0, 1]),
])
def test_a_group_the_command_did_not_run_is_summarised_over_one_duration_and_config(docs, kept_seeds):
    other = build_runs('walk', ('iahm',), 1, 1.0)      # ran iahm: the ahm group is as found
    kept, left = runner.select_runs(docs, other)
    assert [d['seed'] for d in kept] == kept_seeds
    assert len(kept) + len(left) == len(docs)


def test_the_report_gives_each_mechanisms_duration_where_they_differ():
    summary = summarise_runs([_doc(0, duration=2.0), _doc(0, duration=3.0, mechanism='iahm')])
    assert '2 s; runs: ahm 1, iahm 1.' not in '\n'.join(markdown_tables(summary))
    assert 'ahm 2 s; iahm 3 s; runs: ahm 1, iahm 1.' in markdown_tables(summary)
    same = summarise_runs([_doc(0), _doc(0, mechanism='iahm')])
    assert '2 s; runs: ahm 1, iahm 1.' in markdown_tables(same)


def test_a_run_whose_csv_is_gone_is_not_taken_for_finished(tmp_path):
    assert main(['walk', '--mechanism', 'tripod', '--duration', '1', '--repeats', '2', '--jobs', '1', '--no-figures',
                 '--out', str(tmp_path)]) == 0
    (tmp_path / 'walk' / 'tripod' / 'seed_0.csv').unlink()
    assert [d['seed'] for d in runner.load_runs(tmp_path)] == [1]


def test_the_progress_bar_shows_from_the_start(tmp_path, capsys):
    runner.run_specs(build_runs('walk', ('tripod',), 1, 1.0), tmp_path, jobs=1)
    lines = capsys.readouterr().err.splitlines()
    assert '0/1 runs' in lines[0] and 'ETA -:--:--' in lines[0] and '1/1 runs' in lines[1]


def test_a_worker_that_dies_fails_its_runs_instead_of_hanging_the_others(tmp_path):
    """A worker killed (or ended by PyBullet) used to leave multiprocessing.Pool waiting for its
    run for good."""
    specs = build_runs('walk', ('tripod',), 2, 60.0)
    result = []

    def cpu_seconds(process):
        try:
            with open(f'/proc/{process.pid}/stat') as f:
                fields = f.read().rsplit(')', 1)[1].split()
        except OSError:
            return 0.0
        return (int(fields[11]) + int(fields[12])) / os.sysconf('SC_CLK_TCK')

    def kill_a_worker():     # once it is well into its run: past the imports and the world's build
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline:
            busy = [c for c in multiprocessing.active_children() if cpu_seconds(c) > 2.5]
            if busy:
                busy[0].kill()
                return
            time.sleep(0.05)

    killer = threading.Thread(target=kill_a_worker, daemon=True)
    runs = threading.Thread(target=lambda: result.append(runner.run_specs(specs, tmp_path, jobs=2, progress=False)),
                            daemon=True)
    killer.start()
    runs.start()
    runs.join(timeout=120)
    assert not runs.is_alive(), 'run_specs still waits for the killed worker'
    done, skipped, failed = result[0]
    assert failed and all(error == runner.WORKER_DIED for _, error in failed)
    assert done + len(failed) == len(specs) and skipped == 0
    assert sorted(where for where, _ in failed) == sorted(
        s.relpath for s in specs if not (tmp_path / s.relpath).with_suffix('.json').is_file())
