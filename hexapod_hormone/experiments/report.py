"""``summary.json`` and ``report.md``: mean +- SD over repeats of every metric, per scenario x mechanism."""
import math
from pathlib import Path

from . import metrics as m
from .runner import _atomic_write, write_json
from .scenarios import MECHANISMS, NOISE


def summarise_runs(runs):
    """``{scenario: {mechanism: group}}`` with each metric's mean/SD/n/null and the paper's value."""
    groups = {}
    for doc in runs:
        groups.setdefault(doc['scenario'], {}).setdefault(doc['mechanism'], []).append(doc)
    summary = {}
    for scenario in sorted(groups, key=scenario_order):
        summary[scenario] = {}
        for mechanism in sorted(groups[scenario], key=_mechanism_order):
            docs = groups[scenario][mechanism]
            names = [mt.name for mt in m.METRICS if any(mt.name in d['metrics'] for d in docs)]
            base = scenario.split('/')[1] if scenario.startswith('sweep/') else scenario
            summary[scenario][mechanism] = {
                'runs': len(docs),
                'seeds': [d['seed'] for d in docs],
                'durations': sorted({d['duration'] for d in docs}),
                'damage_at': sorted({d['damage_at'] for d in docs if d['damage_at'] is not None}),
                'metrics': {n: m.summarise([d['metrics'].get(n) for d in docs]) for n in names},
                'paper': {n: {'mean': v[0], 'sd': v[1]} for (s, mech, n), v in m.PAPER.items()
                          if s == base and mech == mechanism and not scenario.startswith('sweep/')},
            }
    return summary


def scenario_order(name):
    """Sort key: the paper scenarios in paper order, then sweeps by name."""
    fixed = ('walk', 'damage_r2l3', 'damage_r2r3l3')
    return (fixed.index(name), '') if name in fixed else (len(fixed), name)


def _mechanism_order(name):
    return MECHANISMS.index(name) if name in MECHANISMS else len(MECHANISMS)


def definitions():
    """``{metric: {label, unit, definition}}`` plus the thresholds the definitions name."""
    return {mt.name: {'label': mt.label, 'unit': mt.unit, 'definition': mt.definition} for mt in m.METRICS}


THRESHOLDS = {name: getattr(m, name) for name in (
    'STANCE_THRESHOLD_N', 'FALL_TILT_DEG', 'FALL_RECOVER_TILT_DEG', 'RATE_WINDOW_S', 'RECOVERY_HOLD_S',
    'RECOVERY_HEADING_RATE_DEG_S', 'RECOVERY_SPEED_FRACTION', 'HORMONE_WINDOW_S', 'AFTER_DAMAGE_S')}


def run_name(doc):
    return f'{doc["scenario"]}/{doc["mechanism"]}/seed_{doc["seed"]}'


def write_summary(out, runs, left_out=()):
    """Write ``out/summary.json`` of ``runs``, naming the finished runs ``left_out`` of it (made with
    another duration or config than the rest of their scenario x mechanism); returns the document."""
    doc = {'noise': NOISE, 'thresholds': THRESHOLDS, 'metric_definitions': definitions(),
           'scenarios': summarise_runs(runs), 'left_out': [run_name(d) for d in left_out]}
    write_json(Path(out) / 'summary.json', doc)
    return doc


MAX_DECIMALS = 6


def _decimals(value, digits=3):
    """Decimals that give ``value`` ``digits`` significant digits (0 for |value| >= 10**digits / 10)."""
    if value == 0 or not math.isfinite(value):
        return 2
    return max(0, digits - 1 - math.floor(math.log10(abs(value))))


def fmt(value, decimals=None):
    """A number with 3 significant digits, or ``decimals`` decimals; '-' for None."""
    if value is None:
        return '-'
    return f'{value:.{_decimals(value) if decimals is None else decimals}f}'


def cell(stat):
    """``mean ± SD`` to the decimals of the mean's three significant digits, or more where the SD
    needs them for a significant digit of its own (``mean (n=1)`` for one run); the count of null
    runs."""
    if stat['mean'] is None:
        return f'null ({stat["null"]}/{stat["null"]})'
    if stat['sd'] is None:                     # one run: no SD
        text = f'{fmt(stat["mean"], _decimals(stat["mean"]))} (n=1)'
        return text + (f' ({stat["null"]} null)' if stat['null'] else '')
    d = _decimals(stat['mean'])
    if stat['sd'] > 0 and math.isfinite(stat['sd']):
        d = max(d, min(_decimals(stat['sd'], digits=1), MAX_DECIMALS))   # the SD's own first digit
    text = f'{fmt(stat["mean"], d)} ± {fmt(stat["sd"], d)}'
    return text + (f' (n={stat["n"]}, {stat["null"]} null)' if stat['null'] else '')


def _timing(mechs):
    """A scenario's duration and damage time ("300 s, damage at 90 s"), per mechanism if they differ."""
    def text(group):
        damage = '/'.join(f'{d:g}' for d in group['damage_at'])
        return '/'.join(f'{d:g}' for d in group['durations']) + ' s' + (f', damage at {damage} s' if damage else '')
    texts = {k: text(v) for k, v in mechs.items()}
    if len(set(texts.values())) == 1:
        return next(iter(texts.values()))
    return '; '.join(f'{k} {t}' for k, t in texts.items())


def markdown_tables(summary, heading='###'):
    """One markdown table per scenario: metric rows, a column per mechanism, then the paper's."""
    lines = []
    for scenario, mechs in summary.items():
        runs = ', '.join(f'{k} {v["runs"]}' for k, v in mechs.items())
        lines += [f'{heading} {scenario}', '', f'{_timing(mechs)}; runs: {runs}.', '']
        paper_mechs = [k for k, v in mechs.items() if v['paper']]
        other = any(v['durations'] != [m.PAPER_DURATION] for k, v in mechs.items() if k in paper_mechs)
        header = ['metric', 'unit', *mechs,
                  *[f'paper {k}' + (f' ({m.PAPER_DURATION:g} s runs)' if other else '') for k in paper_mechs]]
        lines += ['| ' + ' | '.join(header) + ' |', '|' + '---|' * len(header)]
        names = [mt for mt in m.METRICS if any(mt.name in v['metrics'] for v in mechs.values())]
        for mt in names:
            row = [mt.label, mt.unit]
            row += [cell(v['metrics'][mt.name]) if mt.name in v['metrics'] else '' for v in mechs.values()]
            for k in paper_mechs:
                p = mechs[k]['paper'].get(mt.name)
                row.append(cell({**p, 'n': 1, 'null': 0}) if p else '')
            lines.append('| ' + ' | '.join(row) + ' |')
        lines.append('')
    return lines


def _table_text(text):
    """``text`` for a markdown table cell: its ``|`` escaped, which would end the cell."""
    return text.replace('|', '\\|')


def write_report(out, summary_doc, figures=()):
    """Write ``out/report.md`` from the summary document and the figure paths."""
    out = Path(out)
    noise = ', '.join(f'`{k}` = {v}' for k, v in summary_doc['noise'].items())
    left = summary_doc.get('left_out', [])
    lines = ['# hexapod_hormone experiment report', '',
             f'The finished runs under `{out}`: mean ± sample SD over the repeats (seeds). Repeats differ '
             f'only by their seed, which drives the small seeded noise applied to every run: {noise} '
             '(the shipped config has none). Runs that gave no value (null) are left out of the mean '
             'and counted.', '']
    if left:
        lines += [f'Left out: {len(left)} finished run(s) made with another duration or config than the '
                  f'runs summarised for their scenario and mechanism: {", ".join(left[:10])}'
                  f'{", ..." if len(left) > 10 else ""}.', '']
    lines += markdown_tables(summary_doc['scenarios'])
    if figures:
        lines += ['## Figures', '']
        lines += [f'![{Path(f).stem}]({Path(f).relative_to(out).as_posix()})' for f in figures]
        lines.append('')
    lines += ['## Metric definitions', '', '| metric | unit | definition |', '|---|---|---|']
    lines += [f'| {d["label"]} (`{k}`) | {d["unit"]} | {_table_text(d["definition"])} |'
              for k, d in summary_doc['metric_definitions'].items()]
    lines += ['', 'Thresholds: ' + ', '.join(f'{k} = {v:g}' for k, v in summary_doc['thresholds'].items()) + '.',
              '']
    path = out / 'report.md'
    _atomic_write(path, lambda f: f.write('\n'.join(lines).encode()))
    return path

