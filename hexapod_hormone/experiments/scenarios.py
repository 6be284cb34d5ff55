"""The paper's experiments as scenarios, and the runs (scenario x mechanism x seed) they expand to.

Repeats differ only by their seed, which drives the world's small seeded noise (:data:`NOISE`:
the shipped config has none, so every scenario run applies it). A run's configuration is built
here, in the parent process, so bad input is refused before anything is written.
"""
import itertools
import math
from dataclasses import dataclass

from ..core.config import last_step_time, load_config, parse_value
from ..core.legs import parse_legs
from ..sim.display import display_problem

MECHANISMS = ('ahm', 'iahm', 'tripod')

# Seeded noise that makes repeats differ (documented in every run's JSON config and in the report).
NOISE = {'sim.heading_jitter_deg': 1.0, 'sim.motor_noise_rad': 0.005}

DEFAULT_DURATION = 300.0       # s, paper: 5 min
DEFAULT_DAMAGE_AT = 90.0       # s, paper: 1.5 min


@dataclass(frozen=True)
class Scenario:
    """One paper experiment: its duration, the legs disabled at ``damage_at`` and its repeats."""

    name: str
    description: str
    repeats: int
    damaged_legs: tuple = ()

    @property
    def damaged(self):
        return bool(self.damaged_legs)


SCENARIOS = {s.name: s for s in (
    Scenario('walk', 'experiment 1: straight walk on six legs from the same start', 10),
    Scenario('damage_r2l3', 'experiment 2, case A: R2 and L3 disabled (lifted) at the damage instant', 5,
             parse_legs('R2,L3')),
    Scenario('damage_r2r3l3', 'experiment 2, case B: R2, R3 and L3 disabled (lifted) at the damage instant', 5,
             parse_legs('R2,R3,L3')),
)}

# Which scenarios each command runs (``sweep`` runs its --scenario, default walk).
COMMANDS = {
    'walk': ('walk',),
    'damage': ('damage_r2l3', 'damage_r2r3l3'),
    'all': ('walk', 'damage_r2l3', 'damage_r2r3l3'),
}
SWEEP_REPEATS = 3
MAX_STEPS = 10_000_000         # control steps per run (11.6 days at 10 Hz; the recording would take 2.7 GB)
NAME_MAX = 255                 # bytes of a file name (Linux, macOS)


@dataclass(frozen=True)
class RunSpec:
    """One run: where it goes (``<scenario>/<mechanism>/seed_<k>``) and its full flat config."""

    scenario: str               # output name: a scenario, or sweep/<base>/<point>
    base: str                   # the paper scenario it instantiates
    mechanism: str
    seed: int
    duration: float
    damage_at: object           # float (s) or None
    damaged_legs: tuple
    config: dict                # Config.to_flat(), JSON-compatible

    @property
    def relpath(self):
        return f'{self.scenario}/{self.mechanism}/seed_{self.seed}'


def seconds_text(t):
    """``t`` as short text that reads back exactly: ``90`` for 90.0, ``123.4567``, never rounded."""
    short = f'{t:g}'
    return short if float(short) == t else repr(float(t))


def damage_schedule(scenario, damage_at):
    """``damage.schedule`` text of a scenario ("90:L3,R2"), or "" without damage."""
    return f'{seconds_text(damage_at)}:{",".join(scenario.damaged_legs)}' if scenario.damaged else ''


# Keys of the ROS graph that the in-process closed loop does not use.
GRAPH_ONLY_KEYS = ('timing', 'cpu_idle_poll')


def check_timing(duration, damage_at, control_period, damaged):
    """ValueError unless the run records at least two steps (at most MAX_STEPS) and the damage falls
    on a recorded one."""
    if not duration / control_period <= MAX_STEPS:
        raise ValueError(f'--duration {duration:g} s is more than {MAX_STEPS:g} control steps of '
                         f'{control_period:g} s')
    steps = round(duration / control_period)
    if steps < 2:
        raise ValueError(f'--duration {duration:g} s is shorter than two control steps ({2 * control_period:g} s): '
                         'a run needs two rows for its metrics')
    last = last_step_time(duration, control_period)
    if damaged and not 0 < damage_at <= last + 1e-9:
        raise ValueError(f'--damage-at {damage_at:g} s must be inside the run: after 0 and at most '
                         f'{last:g} s, the last recorded step of {duration:g} s at {control_period:g} s per step')


def parse_assignments(items):
    """``['a.b=1,2', 'c=x']`` -> ``{'a.b': [1.0, 2.0], 'c': ['x']}`` (typed, order kept)."""
    grid = {}
    for item in items or ():
        key, sep, values = item.partition('=')
        key = key.strip()
        if not sep or not key or not values.strip():
            raise ValueError(f'--set {item!r}: expected KEY=VALUE[,VALUE...]')
        if key in grid:
            raise ValueError(f'--set: key {key!r} given twice')
        grid[key] = [parse_value(key, v) for v in values.split(',')]
        repeated = [v for i, v in enumerate(grid[key]) if v in grid[key][:i]]
        if repeated:
            raise ValueError(f'--set {key}: value {repeated[0]!r} given twice')
    return grid


def _point_name(point):
    """The directory of a sweep point: its assignments sorted by key, so that the order of the
    ``--set`` options does not make the same point twice. ValueError if it is too long a file name."""
    name = '+'.join(f'{k}={v}' for k, v in sorted(point.items())) or 'default'
    if len(name.encode()) > NAME_MAX:
        raise ValueError(f'sweep point {name[:60]}...: its directory name would be {len(name.encode())} bytes, '
                         f'over the {NAME_MAX} a file name may have; sweep fewer keys at once')
    return name


def _damage_instant(command, sweep_scenario, damage_at):
    """``damage_at`` (DEFAULT_DAMAGE_AT if None); ValueError if given where no scenario has damage."""
    if damage_at is None:
        return DEFAULT_DAMAGE_AT
    what = f'sweep --scenario {sweep_scenario}' if command == 'sweep' else command
    names = (sweep_scenario,) if command == 'sweep' else COMMANDS.get(command, ())
    if not any(SCENARIOS[n].damaged for n in names if n in SCENARIOS):
        damaged = '|'.join(n for n, sc in SCENARIOS.items() if sc.damaged)
        raise ValueError(f'--damage-at: {what} has no damage; it applies to damage, all and sweep --scenario {damaged}')
    if not (math.isfinite(damage_at) and damage_at > 0):
        raise ValueError(f'--damage-at {damage_at:g} s must be inside the run: a finite time after 0')
    return damage_at


def build_runs(command, mechanisms, repeats=None, duration=DEFAULT_DURATION, damage_at=None,
               seed=0, config_path=None, assignments=None, sweep_scenario='walk'):
    """Every :class:`RunSpec` of a command; ValueError (nothing run) on any bad input.

    ``assignments`` are ``--set`` items: for ``sweep`` they span the grid (each key a list of values),
    for the other commands each key takes one value and overrides the config. ``damage_at`` None is
    DEFAULT_DAMAGE_AT; a value given for commands without a damage scenario is refused (it would be
    ignored).
    """
    if command not in (*COMMANDS, 'sweep'):
        raise ValueError(f'unknown scenario {command!r}; expected one of {", ".join((*COMMANDS, "sweep"))}')
    for mechanism in mechanisms:
        if mechanism not in MECHANISMS:
            raise ValueError(f'unknown mechanism {mechanism!r}; expected one of {", ".join(MECHANISMS)} or all')
    if not (math.isfinite(duration) and duration > 0):
        raise ValueError(f'--duration must be a positive, finite number of seconds, got {duration:g}')
    if repeats is not None and repeats < 1:
        raise ValueError(f'--repeats must be at least 1, got {repeats}')
    if seed < 0:
        raise ValueError(f'--seed must be non-negative, got {seed}')
    grid = parse_assignments(assignments)
    damage_at = _damage_instant(command, sweep_scenario, damage_at)
    if command == 'sweep':
        if sweep_scenario not in SCENARIOS:
            raise ValueError(f'unknown sweep scenario {sweep_scenario!r}; expected one of {", ".join(SCENARIOS)}')
        if not grid:
            raise ValueError('sweep needs at least one --set KEY=VALUE[,VALUE...]')
        names = (sweep_scenario,)
        points = [dict(zip(grid, values)) for values in itertools.product(*grid.values())]
        fixed = {}
    else:
        many = [k for k, v in grid.items() if len(v) > 1]
        if many:
            raise ValueError(f'--set {many[0]} has several values; a grid is the "sweep" command')
        names, points, fixed = COMMANDS[command], [None], {k: v[0] for k, v in grid.items()}
    reserved = {'mechanism', 'seed', 'damage.schedule'} & (set(grid))
    if reserved:
        raise ValueError(f'--set {sorted(reserved)[0]}: set by the scenario; use --mechanism/--seed/--damage-at')
    graph_only = sorted(set(GRAPH_ONLY_KEYS) & set(grid))
    if graph_only:
        raise ValueError(f'--set {graph_only[0]}: only the ROS graph uses it (scripts/launch.sh --set); the runner\'s '
                         'closed loop is one process, stepped as lock-step steps the graph')
    base = load_config(config_path)
    runs = []
    for name in names:
        scenario = SCENARIOS[name]
        for point in points:
            out_name = name if point is None else f'sweep/{name}/{_point_name(point)}'
            n = repeats or (SWEEP_REPEATS if point is not None else scenario.repeats)
            for mechanism in mechanisms:
                for k in range(seed, seed + n):
                    overrides = {**NOISE, **fixed, **(point or {}), 'mechanism': mechanism, 'seed': k,
                                 'damage.schedule': damage_schedule(scenario, damage_at)}
                    config = base.replace(overrides)
                    check_timing(duration, damage_at, config.control_period, scenario.damaged)
                    if problem := display_problem(config):
                        raise ValueError(problem)
                    runs.append(RunSpec(out_name, name, mechanism, k, float(duration),
                                        float(damage_at) if scenario.damaged else None,
                                        scenario.damaged_legs, config.to_flat()))
    return runs
