"""``ros2 launch hexapod_hormone hexapod.launch.py [name:=value ...]``: the nine nodes of
INTERFACE.md on one parameters file, and with ``record:=`` the recorder too.

Arguments (empty = as in the parameters file):
  params_file:=FILE             the parameters file (default: the package's config/hexapod.yaml)
  mechanism:=ahm|iahm|tripod    timing:=lockstep|realtime    seed:=N    gui:=true|false
  damage:="90:R2,L3"            timed damage (``damage.schedule``); ``none`` clears the file's
  record:=FILE.csv              also record the run (the experiment runner's CSV columns)
  duration:=S                   with record: the launch ends when the record reaches S s of sim time

The values are checked with the package's own config before any node starts (a bad one ends the
launch with the reason) and merged into one parameters file as ``scripts/launch.sh`` does, each
key in the section it lives in, so a node section of the file cannot shadow them. That file is
written beside the record (``FILE.params.yaml``), else to a temporary folder.
``scripts/launch.sh`` adds the status line and the summary PNG.
"""
import math
import tempfile
from pathlib import Path

from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument, OpaqueFunction, Shutdown
from launch_ros.actions import Node

from hexapod_hormone.core.config import (default_config_path, last_step_time, late_damage, load_config, parse_value,
                                         write_params_file)
from hexapod_hormone.core.legs import LEGS
from hexapod_hormone.nodes import interface as ifc

PACKAGE = 'hexapod_hormone'
# launch argument -> config key
OVERRIDES = {'mechanism': 'mechanism', 'timing': 'timing', 'seed': 'seed', 'gui': 'gui',
             'damage': 'damage.schedule'}
ARGUMENTS = {
    'params_file': 'parameters file (empty: the package\'s config/hexapod.yaml)',
    'mechanism': 'ahm | iahm | tripod (empty: from the parameters file)',
    'timing': 'lockstep | realtime (empty: from the parameters file)',
    'seed': 'run seed (empty: from the parameters file)',
    'gui': 'true opens the PyBullet window (empty: from the parameters file)',
    'damage': 'timed damage "T:LEGS;..." e.g. "90:R2,L3"; none = no damage (empty: from the parameters file)',
    'record': 'CSV file to record the run to (empty: no recorder)',
    'duration': 'with record: end the launch at this sim time, s (empty: run until Ctrl-C)',
}


def overrides(values):
    """Config overrides (typed) from the launch arguments given; ValueError for a bad one."""
    result = {}
    for argument, key in OVERRIDES.items():
        text = values.get(argument, '').strip()
        if text:
            result[key] = parse_value(key, '' if argument == 'damage' and text == 'none' else text)
    return result


def record_arguments(values):
    """The recorder's arguments, [] for no recorder; ValueError for a bad record or duration."""
    record, text = values.get('record', '').strip(), values.get('duration', '').strip()
    if not record:
        if text:
            raise ValueError('duration:=... needs record:=FILE.csv (the recorder ends the run)')
        return []
    for path in (Path(record), Path(record).with_suffix('.params.yaml')):
        if path.exists():
            raise ValueError(f'record: {path} exists; name a new file (a record is never overwritten)')
    if not text:
        return ['--out', record]
    try:
        seconds = float(text)
    except ValueError:
        seconds = math.nan
    if not (math.isfinite(seconds) and seconds > 0):
        raise ValueError(f'duration: {text!r} is not a positive number of seconds')
    return ['--out', record, '--duration', text]


def parameters_file(values, changes):
    """The parameters file every node gets: the given one, or a merged copy when values change.
    Nothing is written before the file and the values are known to be valid."""
    source = Path(values.get('params_file', '').strip() or default_config_path())
    config = load_config(source, changes)          # refuses a bad file, key or value
    duration = values.get('duration', '').strip()
    late = late_damage(config.damage.schedule, float(duration), config.control_period) if duration else None
    if late is not None:
        raise ValueError(f'damage at t = {late:g} s comes after the last recorded step of the run (t = '
                         f'{last_step_time(float(duration), config.control_period):g} s for duration {duration})')
    record = values.get('record', '').strip()
    if record:
        Path(record).parent.mkdir(parents=True, exist_ok=True)
    if not changes:
        return str(source)
    target = (Path(record).with_suffix('.params.yaml') if record
              else Path(tempfile.mkdtemp(prefix='hexapod_launch_')) / 'params.yaml')
    write_params_file(source, target, changes)
    return str(target)


def nodes(values):
    """The nodes for the launch argument ``values`` (a dict of strings)."""
    recorder = record_arguments(values)
    params = parameters_file(values, overrides(values))
    actions = [Node(package=PACKAGE, executable='sim_node', name=ifc.SIM_NODE, parameters=[params], output='screen')]
    actions += [Node(package=PACKAGE, executable='cpg_node', name=ifc.cpg_node_name(leg),
                     parameters=[params, {'leg': leg}], output='screen') for leg in LEGS]
    actions += [Node(package=PACKAGE, executable=executable, name=name, parameters=[params], output='screen')
                for executable, name in (('hormone_node', ifc.GLAND_NODE), ('damage_injector', ifc.DAMAGE_NODE))]
    if recorder:
        actions.append(Node(package=PACKAGE, executable='recorder', name='hexapod_recorder', arguments=recorder,
                            parameters=[params], output='screen', on_exit=Shutdown(reason='the recorder finished')))
    return actions


def _setup(context):
    try:
        return nodes(context.launch_configurations)
    except ValueError as exc:
        raise RuntimeError(f'hexapod.launch.py: {exc}') from None


def generate_launch_description():
    return LaunchDescription([*(DeclareLaunchArgument(name, default_value='', description=text)
                                for name, text in ARGUMENTS.items()),
                              OpaqueFunction(function=_setup)])
