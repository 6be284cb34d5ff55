"""The one typed configuration of hexapod_hormone (MODEL.md §1-6).

Every tunable number of the package is a field here, with its description and allowed range or
choices as field metadata. The YAML file in ``config/`` is a ROS 2 parameters file: shared keys
under ``/**: ros__parameters`` as nested mappings, which flatten to the dotted ROS parameter names
(``hormone.alpha``). The nodes declare their ROS parameters from this metadata, and the experiment
runner reads the same file, so no constant is written twice.
"""
import dataclasses
import math
from dataclasses import dataclass, field
from pathlib import Path

import yaml

from .legs import parse_legs


def _f(default, desc, lo=None, hi=None, choices=None):
    """A config field with its description and range (inclusive) or choices as metadata."""
    return field(default=default, metadata={'desc': desc, 'range': (lo, hi), 'choices': choices})


@dataclass(frozen=True)
class CpgConfig:
    """Module I (SO(2) oscillator, MODEL.md §2) and module II (PCPG, §3)."""

    self_weight: float = _f(1.4, 'SO(2) self-connection weight w11 = w22', 0.5, 3.0)
    cross_weight: float = _f(0.18, 'SO(2) cross weight; w12 = -w21 = cross_weight + MI', 0.0, 1.0)
    bias: float = _f(0.0, 'SO(2) neuron bias b (0.01 in teaching code)', -0.1, 0.1)
    pcpg_threshold: float = _f(0.85, 'PCPG: output o_k >= threshold counts as the up state', 0.0, 0.99)
    pcpg_initial_up: int = _f(19, 'PCPG: nominal up-phase length before one is measured (steps)', 1, 1000)
    pcpg_initial_down: int = _f(88, 'PCPG: nominal down-phase length before one is measured (steps)', 1, 1000)
    mapping: str = _f('amosii', 'motor mapping: AMOSIIv2 angle ranges or the teaching-code fallback',
                      choices=('amosii', 'teaching'))


@dataclass(frozen=True)
class HormoneConfig:
    """The gland: stimulus H_G, concentration H_C and binding H_R (MODEL.md §4, Eqs. 1-4)."""

    alpha: float = _f(0.219, 'stimulation rate alpha of Eqs. 1-2', 0.0, 1.0)
    beta: float = _f(0.2185, 'decay beta: clearance fraction or retention factor (Eqs. 1-2)', 0.0, 1.0)
    gamma: float = _f(0.0005, 'binding rate gamma_i of Eq. 3 (all legs)', 0.0, 1.0)
    decay_convention: str = _f('clearance', 'clearance: H -= beta*H (default); retention: literal Eq. 1',
                               choices=('clearance', 'retention'))
    window: int = _f(50, 'stimulus window: control steps of the contact/CTr correlation', 2, 10000)
    contact_signal: str = _f('force', 'gland input: raw contact force or thresholded 0/1 contact',
                             choices=('force', 'binary'))
    contact_threshold: float = _f(2.0, 'binary contact: force above this is contact (N)', 0.0, 1000.0)
    stimulus_reduction: str = _f('mean', 'H_G from per-leg |r|: mean over legs, or sum clipped to 1',
                                 choices=('mean', 'sum'))
    mi_gain: float = _f(0.17, 'Eq. 4 gain: MI = mi_gain*H_C + mi_offset', 0.0, 1.0)
    mi_offset: float = _f(0.02, 'Eq. 4 offset', 0.0, 1.0)
    mi_min: float = _f(0.02, 'lower clip of MI', 0.0, 1.0)
    mi_max: float = _f(0.19, 'upper clip of MI', 0.0, 1.0)


@dataclass(frozen=True)
class ReceptorConfig:
    """iAHM receptor schedule (MODEL.md §4); AHM always uses 'always'."""

    schedule: str = _f('round_robin', 'iAHM receptor schedule', choices=('round_robin', 'staggered', 'always'))
    slot_steps: int = _f(20, 'control steps per receptor slot (20 = 2 s)', 1, 10000)


@dataclass(frozen=True)
class TripodConfig:
    """Baseline: the same CPGs phase-locked to a tripod at a constant MI, no hormone."""

    frequency_input: float = _f(0.1, 'constant MI of the tripod baseline', 0.02, 0.19)


@dataclass(frozen=True)
class SimConfig:
    """PyBullet world (MODEL.md §5)."""

    substeps: int = _f(24, 'physics steps per control step (24 at 0.1 s = 1/240 s)', 1, 1000)
    solver_iterations: int = _f(50, 'PyBullet constraint solver iterations', 1, 1000)
    servo_rate: float = _f(24.0, 'rate (1/s) at which a joint motor closes its position error: it drives '
                           'the joint at servo_rate x error, up to the servo speed limit (PyBullet '
                           'positionGain = servo_rate x physics step; 24 = PyBullet\'s default gain 0.1 at '
                           '1/240 s)', 0.1, 10000.0)
    foot_friction: float = _f(1.5, 'lateral friction of the rubber feet', 0.0, 10.0)
    ground_friction: float = _f(1.0, 'lateral friction of the ground plane', 0.0, 10.0)
    body_friction: float = _f(0.5, 'lateral friction of every robot link but the feet (trunk, belly, leg '
                              'segments; PyBullet\'s default 0.5): the belly carries weight after damage', 0.0, 10.0)
    foot_stiffness: float = _f(3.0e4, 'foot-ground contact stiffness (rubber feet, N/m); 0 = rigid contact',
                               0.0, 1.0e7)
    foot_damping: float = _f(300.0, 'foot-ground contact damping (N s/m), used with foot_stiffness', 0.0, 1.0e5)
    merge_fixed_links: bool = _f(True, 'load the URDF with fixed links (shoulders, feet) merged into their '
                                 'parents (faster; same masses and inertias)')
    settle_time: float = _f(1.0, 'hold the stance posture this long before t = 0 (s)', 0.0, 10.0)
    heading_jitter_deg: float = _f(0.0, 'seeded uniform jitter of the start heading (+- deg)', 0.0, 45.0)
    motor_noise_rad: float = _f(0.0, 'seeded Gaussian noise SD added to each joint target (rad)', 0.0, 0.5)
    contact_noise_n: float = _f(0.0, 'seeded Gaussian noise SD added to each foot contact (N)', 0.0, 50.0)


@dataclass(frozen=True)
class DamageConfig:
    """Disabled legs (MODEL.md §6)."""

    mode: str = _f('lifted', 'how a disabled leg behaves', choices=('lifted', 'limp', 'locked'))
    schedule: str = _f('', 'timed damage, "T:LEGS;T:LEGS" (e.g. "90:R2,L3"; "T:" restores all)')


@dataclass(frozen=True)
class Config:
    """Every parameter of the model, the world and the run."""

    mechanism: str = _f('iahm', 'hormone mechanism (tripod: fixed-MI baseline, no hormone)',
                        choices=('ahm', 'iahm', 'tripod'))
    timing: str = _f('lockstep', 'ROS graph timing: lockstep (deterministic) or realtime',
                     choices=('lockstep', 'realtime'))
    control_period: float = _f(0.1, 'control step dt_c (s)', 0.01, 1.0)
    seed: int = _f(0, 'seed of the run (noise, jitter)', 0, 2**31 - 1)
    gui: bool = _f(False, 'open the PyBullet GUI window instead of running headless')
    cpu_idle_poll: str = _f('auto', 'lock-step only: while the run goes on, the sim node keeps idle CPUs polling '
                            'instead of halting (a PM QoS CPU latency request of 0 us on /dev/cpu_dma_latency: '
                            'machine-wide, needs root), so the message chain does not wait for halted CPUs to wake; '
                            'auto = where the cpuidle driver is haltpoll (a KVM guest), always = wherever it can, '
                            'never (no on/off: YAML reads those as booleans)', choices=('auto', 'always', 'never'))
    cpg: CpgConfig = field(default_factory=CpgConfig)
    hormone: HormoneConfig = field(default_factory=HormoneConfig)
    receptors: ReceptorConfig = field(default_factory=ReceptorConfig)
    tripod: TripodConfig = field(default_factory=TripodConfig)
    sim: SimConfig = field(default_factory=SimConfig)
    damage: DamageConfig = field(default_factory=DamageConfig)

    def __post_init__(self):
        _validate(self)

    @property
    def physics_dt(self):
        """Physics step (s) = control period / substeps."""
        return self.control_period / self.sim.substeps

    @property
    def position_gain(self):
        """PyBullet's per-physics-step position gain of the joint motors = servo_rate x physics_dt,
        so the servo's time constant (1 / servo_rate) does not change with the physics step."""
        return self.sim.servo_rate * self.physics_dt

    @property
    def receptor_schedule(self):
        """The schedule in force: 'always' for AHM and the tripod, else the configured one."""
        return self.receptors.schedule if self.mechanism == 'iahm' else 'always'

    def to_flat(self):
        """All parameters as ``{'hormone.alpha': 0.219, ...}`` (the ROS parameter names)."""
        return dict(_flatten(self))

    def replace(self, overrides):
        """A new validated config with ``{'dotted.key': value}`` applied; unknown keys are refused."""
        flat = self.to_flat()
        for key, value in overrides.items():
            if key not in flat:
                raise ValueError(f'unknown config key {key!r}; known keys: {", ".join(sorted(flat))}')
            flat[key] = value
        return from_flat(flat)


SECTIONS = {'cpg': CpgConfig, 'hormone': HormoneConfig, 'receptors': ReceptorConfig,
            'tripod': TripodConfig, 'sim': SimConfig, 'damage': DamageConfig}


def _flatten(obj, prefix=''):
    for f in dataclasses.fields(obj):
        value = getattr(obj, f.name)
        if dataclasses.is_dataclass(value):
            yield from _flatten(value, prefix + f.name + '.')
        else:
            yield prefix + f.name, value


def field_specs():
    """``{dotted_key: (type, default, description, (lo, hi), choices)}`` for every leaf field."""
    specs = {}
    for top in dataclasses.fields(Config):
        if top.name in SECTIONS:
            for f in dataclasses.fields(SECTIONS[top.name]):
                specs[f'{top.name}.{f.name}'] = _spec(f)
        else:
            specs[top.name] = _spec(top)
    return specs


def _spec(f):
    kind = {'float': float, 'int': int, 'str': str, 'bool': bool}[f.type if isinstance(f.type, str)
                                                                  else f.type.__name__]
    return kind, f.default, f.metadata['desc'], f.metadata['range'], f.metadata['choices']


def coerce(key, value, kind):
    """Convert ``value`` to the field type ``kind`` or raise ``ValueError`` naming the key."""
    if kind is bool and isinstance(value, bool):
        return value
    if kind is float and isinstance(value, (int, float)) and not isinstance(value, bool):
        return float(value)
    if kind is int and isinstance(value, int) and not isinstance(value, bool):
        return value
    if kind is str and isinstance(value, str):
        return value
    raise ValueError(f'{key}: {value!r} has type {type(value).__name__}, expected {kind.__name__}')


def _validate(cfg):
    specs = field_specs()
    flat = cfg.to_flat()
    for key, (kind, _, _, (lo, hi), choices) in specs.items():
        value = coerce(key, flat[key], kind)
        if kind is float and not math.isfinite(value):
            raise ValueError(f'{key}: {value!r} is not a finite number')
        if choices is not None and value not in choices:
            raise ValueError(f'{key}: {value!r} is not one of {", ".join(choices)}')
        if lo is not None and not lo <= value <= hi:
            raise ValueError(f'{key}: {value!r} is out of range [{lo}, {hi}]')
    h = cfg.hormone
    if h.mi_min > h.mi_max:
        raise ValueError(f'hormone.mi_min {h.mi_min} must not exceed hormone.mi_max {h.mi_max}')
    if cfg.position_gain > 1.0:
        raise ValueError(f'sim.servo_rate {cfg.sim.servo_rate} x physics step {cfg.physics_dt:.6g} s = '
                         f'{cfg.position_gain:.6g}: a motor cannot close more than its whole position '
                         f'error in one physics step (at most {1.0 / cfg.physics_dt:.6g} 1/s here)')
    parse_schedule(cfg.damage.schedule)


def parse_schedule(text):
    """Parse ``damage.schedule`` ``"90:R2,L3; 200:"`` into ``[(90.0, ('L3', 'R2')), (200.0, ())]``.

    Each entry sets the disabled legs from time T on (an empty list restores all legs); times must be
    non-negative and strictly increasing.
    """
    entries = []
    for part in (p.strip() for p in text.split(';')):
        if not part:
            continue
        time_text, sep, legs_text = part.partition(':')
        if not sep:
            raise ValueError(f'damage.schedule: entry {part!r} is not of the form "T:LEGS"')
        try:
            t = float(time_text)
        except ValueError:
            raise ValueError(f'damage.schedule: time {time_text!r} in {part!r} is not a number') from None
        if not math.isfinite(t) or t < 0 or (entries and t <= entries[-1][0]):
            raise ValueError(f'damage.schedule: time {t} must be finite, >= 0 and increasing')
        try:
            legs = parse_legs(legs_text)
        except ValueError as exc:
            raise ValueError(f'damage.schedule: {exc}') from None
        entries.append((t, legs))
    return entries


def last_step_time(duration, control_period):
    """Sim time of the last recorded step of a ``duration`` s run (its rows are t < duration)."""
    return (round(duration / control_period) - 1) * control_period


def late_damage(schedule, duration, control_period):
    """The time of the first ``damage.schedule`` entry after the last recorded step of a
    ``duration`` s run (which would never reach its record), or None."""
    last = last_step_time(duration, control_period)
    return next((t for t, _ in parse_schedule(schedule) if t > last + 1e-9), None)


def from_flat(flat):
    """Build a validated :class:`Config` from dotted keys; unknown keys and bad values are refused."""
    specs = field_specs()
    unknown = sorted(set(flat) - set(specs))
    if unknown:
        raise ValueError(f'unknown config key(s) {", ".join(unknown)}; known keys: {", ".join(sorted(specs))}')
    top, sections = {}, {name: {} for name in SECTIONS}
    for key, value in flat.items():
        value = coerce(key, value, specs[key][0])
        section, _, name = key.partition('.')
        if name:
            sections[section][name] = value
        else:
            top[key] = value
    return Config(**top, **{name: SECTIONS[name](**kw) for name, kw in sections.items()})


def flatten_mapping(mapping, prefix=''):
    """Nested YAML mapping to dotted keys (``{'hormone': {'alpha': 1}}`` -> ``{'hormone.alpha': 1}``)."""
    flat = {}
    for key, value in mapping.items():
        if isinstance(value, dict):
            flat.update(flatten_mapping(value, f'{prefix}{key}.'))
        else:
            flat[f'{prefix}{key}'] = value
    return flat


def default_config_path():
    """``config/hexapod.yaml`` of the source tree or of the installed package share directory."""
    from .paths import share_file
    return share_file('config', 'hexapod.yaml')


# Standard ROS node parameters that may stand in the file (``ros2 param dump`` writes the last two
# as well), and the CPG node's own ``leg``; they are not model parameters.
ROS_NODE_KEYS = ('use_sim_time', 'start_type_description_service', 'leg')


def load_config(path=None, overrides=None):
    """Load the ROS parameters YAML at ``path`` (default: the shipped one), then ``overrides``.

    The file has shared keys under ``/**`` and may have node keys under node names (``hexapod_sim``,
    ...; the shipped file has none: rcl applies those after a command line's ``-p``, which they would beat);
    all of them are keys of the one :class:`Config`, merged in file order. A ``ros2 param dump`` of
    one node (a single ``/<node>`` section) is a valid file too.
    """
    path = Path(path) if path is not None else default_config_path()
    try:
        doc = yaml.safe_load(path.read_text())
    except (OSError, yaml.YAMLError) as exc:
        raise ValueError(f'cannot read config {path}: {exc}') from None
    if not isinstance(doc, dict) or not any(isinstance(v, dict) and 'ros__parameters' in v for v in doc.values()):
        raise ValueError(f'config {path}: expected a ROS parameters file: sections ("/**" or node names) '
                         'each holding "ros__parameters:"')
    flat = {}
    for node, section in doc.items():
        if isinstance(section, dict) and isinstance(section.get('ros__parameters'), dict):
            for key in ROS_NODE_KEYS:
                section['ros__parameters'].pop(key, None)
        if not isinstance(section, dict) or set(section) != {'ros__parameters'}:
            raise ValueError(f'config {path}: section {node!r} must hold exactly "ros__parameters:"')
        params = section['ros__parameters']
        if params is not None and not isinstance(params, dict):
            raise ValueError(f'config {path}: "ros__parameters" of section {node!r} must be a mapping of '
                             f'keys to values, not {type(params).__name__}')
        flat.update(flatten_mapping(params or {}))
    flat.update(overrides or {})
    return from_flat(flat)


def parse_value(key, text):
    """A command-line ``key=value`` string converted to the type of config key ``key``."""
    specs = field_specs()
    if key not in specs:
        raise ValueError(f'unknown config key {key!r}; known keys: {", ".join(sorted(specs))}')
    kind = specs[key][0]
    if kind is bool:
        if text.lower() not in ('true', 'false'):
            raise ValueError(f'{key}: {text!r} is not true or false')
        return text.lower() == 'true'
    try:
        return kind(text)
    except ValueError:
        raise ValueError(f'{key}: {text!r} is not a valid {kind.__name__}') from None


def write_params_file(source, target, overrides):
    """Copy the parameters file ``source`` to ``target`` with ``overrides`` set where each key lives
    (its node section if it has one there, else ``/**``); the result is validated first.

    A file without a ``/**`` section (a ``ros2 param dump`` of one node) holds values for its own
    nodes only, so then the whole merged config is written under ``/**``, for every node, with
    ``use_sim_time: true`` (every node of the graph follows the simulator's ``/clock``).
    """
    doc = yaml.safe_load(Path(source).read_text())
    config = load_config(source, overrides)  # refuses bad keys and values before anything is written
    values = config.to_flat()
    if '/**' not in doc:
        shared = {'use_sim_time': True}
        for key, value in values.items():
            _set_nested(shared, key, value)
        doc = {'/**': {'ros__parameters': shared}}
    for key in overrides:
        section = next((node for node, body in doc.items()
                        if key in flatten_mapping(body['ros__parameters'] or {})), '/**')
        _set_nested(doc[section]['ros__parameters'], key, values[key])
    Path(target).write_text(yaml.safe_dump(doc, sort_keys=False))
    return config


def _set_nested(mapping, key, value):
    """``mapping['a']['b'] = value`` for the dotted ``key`` 'a.b' (creating the levels)."""
    *parents, leaf = key.split('.')
    for name in parents:
        mapping = mapping.setdefault(name, {})
    mapping[leaf] = value


def main(argv=None):
    """``python -m hexapod_hormone.core.config [--config F] [--write OUT] [--set key=value ...]``:
    validate a parameters file with overrides; with ``--write``, write the merged file."""
    import argparse
    import sys
    parser = argparse.ArgumentParser(description=main.__doc__)
    parser.add_argument('--config', default=None, help='parameters file (default: the shipped one)')
    parser.add_argument('--write', default=None, help='write the merged parameters file here')
    parser.add_argument('--set', action='append', default=[], metavar='KEY=VALUE')
    parser.add_argument('--duration', type=float, default=None,
                        help='refuse damage scheduled after this run length (s), and a run of fewer than two steps')
    parser.add_argument('--print', default='', metavar='KEY[,KEY...]',
                        help='print these keys of the merged configuration, space-separated')
    options = parser.parse_args(argv)
    try:
        overrides = {}
        for item in options.set:
            key, sep, text = item.partition('=')
            if not sep:
                raise ValueError(f'--set {item!r} is not KEY=VALUE')
            overrides[key] = parse_value(key, text)
        source = options.config or default_config_path()
        config = load_config(source, overrides)
        if options.duration is not None:
            _check_duration(config, options.duration)
        if options.write:
            write_params_file(source, options.write, overrides)
        flat = config.to_flat()
        keys = [k for k in options.print.split(',') if k]
        unknown = [k for k in keys if k not in flat]
        if unknown:
            raise ValueError(f'--print: unknown key(s) {", ".join(unknown)}')
    except (ValueError, OSError) as exc:
        print(f'error: {exc}', file=sys.stderr)
        return 2
    if keys:
        print(' '.join(str(flat[k]).lower() if isinstance(flat[k], bool) else str(flat[k]) for k in keys))
    return 0


def _check_duration(config, duration):
    """ValueError for a run of ``duration`` s that records fewer than two steps or ends before a
    scheduled damage."""
    if duration < 2 * config.control_period - 1e-9:
        raise ValueError(f'--duration {duration:g} s is shorter than two control steps '
                         f'({2 * config.control_period:g} s): a record needs two rows for its summary')
    late = late_damage(config.damage.schedule, duration, config.control_period)
    if late is not None:
        raise ValueError(f'damage at t = {late:g} s comes after the last recorded step of the run (t = '
                         f'{last_step_time(duration, config.control_period):g} s for --duration {duration:g}); '
                         'give an earlier --damage time, or --damage none')


if __name__ == '__main__':
    raise SystemExit(main())
