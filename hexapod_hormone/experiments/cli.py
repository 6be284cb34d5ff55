"""``python -m hexapod_hormone.experiments {walk,damage,sweep,all}``: the paper's experiments.

Exit codes: 0 done, 1 some run failed (the others are done and summarised), 2 bad input
(nothing written), 130 interrupted (finished runs kept).
"""
import argparse
import os
import sys
from pathlib import Path

from .scenarios import DEFAULT_DAMAGE_AT, DEFAULT_DURATION, MECHANISMS, NOISE, SCENARIOS, build_runs

EXAMPLES = """examples:
  experiments all --out results                      # paper reproduction: walk + damage, every mechanism
  experiments walk --mechanism iahm --repeats 3 --duration 60
  experiments damage --duration 3 --damage-at 1.5 --out /tmp/quick
  experiments sweep --set hormone.decay_convention=clearance,retention --set hormone.gamma=0.0005,0.005
"""


def _directory(text):
    """``--out``: a path; an empty one (which would mean the current directory) is refused."""
    if not text.strip():
        raise argparse.ArgumentTypeError('must not be empty (use . for the current directory)')
    return Path(text)


def parser():
    common = argparse.ArgumentParser(add_help=False)
    common.add_argument('--mechanism', default='all', help=f'{"|".join(MECHANISMS)}|all (default all)')
    common.add_argument('--repeats', type=int, default=None,
                        help='seeds per mechanism (default: walk 10, damage 5, sweep 3)')
    common.add_argument('--duration', type=float, default=DEFAULT_DURATION, help='s per run (default 300)')
    common.add_argument('--damage-at', type=float, default=None,
                        help=f's, when the damage scenarios disable legs (default {DEFAULT_DAMAGE_AT:g}; '
                             'refused for walk and sweep --scenario walk, which have none; after 0 and at most '
                             'the last recorded step)')
    common.add_argument('--seed', type=int, default=0, help='first seed; repeat k uses seed+k (default 0)')
    common.add_argument('--jobs', type=int, default=os.cpu_count() or 1, help='worker processes (default: all cores)')
    common.add_argument('--out', type=_directory, default=Path('results'), help='output directory (default results)')
    common.add_argument('--gif', action='store_true', help='also write a GIF of one run (World.render)')
    common.add_argument('--config', type=Path, default=None, help='ROS parameters YAML (default: the shipped one)')
    common.add_argument('--set', action='append', default=[], metavar='KEY=V[,V...]',
                        help='config override; for sweep, the grid (repeatable)')
    common.add_argument('--no-figures', action='store_true', help='skip the figures')
    common.add_argument('--overwrite', action='store_true',
                        help='replace finished runs made with another duration or config (default: refuse)')
    noise = ', '.join(f'{k}={v}' for k, v in NOISE.items())
    top = argparse.ArgumentParser(prog='experiments', description=__doc__.splitlines()[0],
                                  epilog=EXAMPLES + f'\nevery run applies the seeded noise {noise}',
                                  formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = top.add_subparsers(dest='command', required=True, metavar='{walk,damage,sweep,all}')
    sub.add_parser('walk', parents=[common], help='experiment 1: 5 min straight walk, 10 repeats')
    sub.add_parser('damage', parents=[common], help='experiment 2: R2+L3 and R2+R3+L3 disabled at 90 s, 5 repeats')
    sw = sub.add_parser('sweep', parents=[common], help='grid over --set keys, every point x seeds')
    sw.add_argument('--scenario', default='walk', help=f'the scenario swept: {"|".join(SCENARIOS)} (default walk)')
    sub.add_parser('all', parents=[common], help='the full paper reproduction (walk + damage)')
    return top


def _fail(message):
    print(f'experiments: error: {message}', file=sys.stderr)
    return 2


def main(argv=None):
    try:
        args = parser().parse_args(argv)
    except SystemExit as exc:          # argparse already printed its message; exit 2 on bad input
        return exc.code
    mechanisms = MECHANISMS if args.mechanism == 'all' else (args.mechanism,)
    if args.jobs < 1:
        return _fail(f'--jobs must be at least 1, got {args.jobs}')
    if args.out.exists() and not args.out.is_dir():
        return _fail(f'--out {args.out} exists and is not a directory')
    try:
        specs = build_runs(args.command, mechanisms, args.repeats, args.duration, args.damage_at, args.seed,
                           args.config, args.set, getattr(args, 'scenario', 'walk'))
    except ValueError as exc:
        return _fail(exc)
    from . import figures, report, runner     # after validation: heavy imports only for real work
    problem = _out_problem(args, specs, runner)
    if problem:
        return _fail(problem)
    try:
        return _run(args, specs, figures, report, runner)
    except KeyboardInterrupt:
        print('\nexperiments: interrupted; every finished run is kept (re-run to resume)', file=sys.stderr)
        return 130


def _out_problem(args, specs, runner):
    """Why the runs cannot go to ``--out`` (finished runs of another config there, not creatable), or ''."""
    clash = runner.conflicts(specs, args.out)
    if clash and not args.overwrite:
        where, keys = clash[0]
        return (f'{len(clash)} finished run(s) under {args.out} were made with another duration or config '
                f'(e.g. {where}: {", ".join(keys[:4])}{", ..." if len(keys) > 4 else ""}); '
                'use another --out, or --overwrite to replace them')
    try:
        args.out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        return f'cannot create --out {args.out}: {exc.strerror}'
    return '' if os.access(args.out, os.W_OK) else f'--out {args.out} is not writable'


def _run(args, specs, figures, report, runner):
    """Run the specs, then write the summary, figures and report; returns the exit code."""
    gif_spec = _gif_choice(specs) if args.gif else None
    ran, skipped, failed = runner.run_specs(specs, args.out, args.jobs, gif_spec)
    runs, left = runner.select_runs(runner.load_runs(args.out), specs)
    if left:
        print(f'experiments: left out of the summary: {len(left)} run(s) under {args.out} made with another '
              f'duration or config (e.g. {report.run_name(left[0])})',
              file=sys.stderr)
    summary = report.write_summary(args.out, runs, left)
    made = [] if args.no_figures else figures.make_figures(args.out, runs, summary['scenarios'])
    path = report.write_report(args.out, summary, made)
    print(f'{ran} run(s) done, {skipped} skipped; report: {path}', file=sys.stderr)
    if failed:
        print(f'experiments: {len(failed)} run(s) failed and wrote nothing: '
              + '; '.join(f'{where}: {error}' for where, error in failed), file=sys.stderr)
        return 1
    return 0


def _gif_choice(specs):
    """The run to animate: a damage run if there is one, iAHM if present, lowest seed."""
    return min(specs, key=lambda s: (s.damage_at is None, s.mechanism != 'iahm', s.scenario, s.seed))


if __name__ == '__main__':
    sys.exit(main())
