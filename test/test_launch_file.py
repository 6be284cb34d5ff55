"""launch/hexapod.launch.py, for ``ros2 launch hexapod_hormone hexapod.launch.py``.

launch and launch_ros cannot be installed here, so the launch file is loaded with stand-ins for
their classes that record how they are called. The nodes it describes are then started the way
launch_ros starts a ``Node`` action (executable, its arguments, ``--ros-args -r __node:=<name>``,
one ``--params-file`` per parameters entry, a dict written to a file under ``/**``), which checks
this package's side of the contract, not launch_ros itself.
"""
import csv
import importlib.util
import re
import signal
import subprocess
import sys
import types
from pathlib import Path

import pytest
import yaml

from graph_harness import EXECUTABLES, ROOT, assert_stopped_cleanly, new_domain, ros_env
from hexapod_hormone.core.config import default_config_path, load_config
from hexapod_hormone.core.legs import LEGS

LAUNCH_FILE = ROOT / 'launch' / 'hexapod.launch.py'
NODES = {'hexapod_sim': 'sim_node', **{f'cpg_{leg}': 'cpg_node' for leg in LEGS},
         'hormone_gland': 'hormone_node', 'damage_injector': 'damage_injector'}


class Recorded:
    """Stands in for a launch class: keeps its call's arguments."""

    def __init__(self, *args, **kwargs):
        self.args, self.kwargs = args, kwargs


@pytest.fixture
def launch_file(monkeypatch):
    for name, classes in {'launch': ('LaunchDescription',), 'launch.actions': ('DeclareLaunchArgument',
                          'OpaqueFunction', 'Shutdown'), 'launch_ros': (), 'launch_ros.actions': ('Node',)}.items():
        module = types.ModuleType(name)
        for cls in classes:
            setattr(module, cls, type(cls, (Recorded,), {}))
        monkeypatch.setitem(sys.modules, name, module)
    spec = importlib.util.spec_from_file_location('hexapod_launch', LAUNCH_FILE)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def declared(launch_file):
    """{argument: (default, description)} and the OpaqueFunction of the launch description."""
    (actions,) = launch_file.generate_launch_description().args
    arguments = {a.args[0]: (a.kwargs['default_value'], a.kwargs['description'])
                 for a in actions if type(a).__name__ == 'DeclareLaunchArgument'}
    (opaque,) = [a for a in actions if type(a).__name__ == 'OpaqueFunction']
    return arguments, opaque


def describe(launch_file, **given):
    """The Node actions for ``name:=value`` launch arguments (the defaults for the others)."""
    arguments, opaque = declared(launch_file)
    assert set(given) <= set(arguments), set(given) - set(arguments)
    context = types.SimpleNamespace(launch_configurations={**{k: d for k, (d, _) in arguments.items()}, **given})
    return {node.kwargs['name']: node.kwargs for node in opaque.kwargs['function'](context)}


def console_scripts():
    return set(re.findall(r"'(\w+) = hexapod_hormone\.", (ROOT / 'setup.py').read_text()))


def test_every_argument_is_declared_empty_with_a_description(launch_file):
    arguments, _ = declared(launch_file)
    assert set(arguments) == {'params_file', 'mechanism', 'timing', 'seed', 'gui', 'damage', 'record', 'duration'}
    assert all(default == '' and len(text) > 20 for default, text in arguments.values())


def test_by_default_the_nine_nodes_of_interface_run_on_the_shipped_parameters_file(launch_file):
    nodes = describe(launch_file)
    assert {name: node['executable'] for name, node in nodes.items()} == NODES
    assert all(node['package'] == 'hexapod_hormone' and node['output'] == 'screen' for node in nodes.values())
    assert set(NODES.values()) <= console_scripts()
    shipped = str(default_config_path())
    for name, node in nodes.items():
        extra = [{'leg': name[4:]}] if name.startswith('cpg_') else []
        assert node['parameters'] == [shipped, *extra]


def test_values_are_merged_into_one_file_beside_the_record(launch_file, tmp_path):
    record = tmp_path / 'runs' / 'one.csv'
    nodes = describe(launch_file, mechanism='ahm', seed='3', gui='true', timing='realtime', damage='2:R2',
                     record=str(record), duration='5')
    params = str(record.with_suffix('.params.yaml'))
    assert all(node['parameters'][0] == params for node in nodes.values())
    config = load_config(params)
    assert (config.mechanism, config.seed, config.gui, config.timing, config.damage.schedule) == \
        ('ahm', 3, True, 'realtime', '2:R2')
    doc = yaml.safe_load(Path(params).read_text())
    assert doc['/**']['ros__parameters']['gui'] is True    # where the shipped file keeps it
    recorder = nodes['hexapod_recorder']
    assert recorder['executable'] == 'recorder' and 'recorder' in console_scripts()
    assert recorder['arguments'] == ['--out', str(record), '--duration', '5']
    assert type(recorder['on_exit']).__name__ == 'Shutdown'
    assert not record.exists()           # the recorder writes it


def test_damage_none_clears_the_schedule_of_the_parameters_file(launch_file, tmp_path):
    source = tmp_path / 'mine.yaml'
    source.write_text('/**:\n  ros__parameters:\n    damage:\n      schedule: "90:R2,L3"\n')
    assert load_config(describe(launch_file, params_file=str(source))['hexapod_sim']['parameters'][0]) \
        .damage.schedule == '90:R2,L3'
    merged = describe(launch_file, params_file=str(source), damage='none')['hexapod_sim']['parameters'][0]
    assert load_config(merged).damage.schedule == ''
    assert 'schedule: 90:R2,L3' in source.read_text().replace('"', '')   # the given file is not changed


@pytest.mark.parametrize('given,message', [
    ({'mechanism': 'walk'}, "mechanism: 'walk' is not one of ahm, iahm, tripod"),
    ({'seed': 'abc'}, "seed: 'abc' is not a valid int"),
    ({'gui': 'maybe'}, "gui: 'maybe' is not true or false"),
    ({'damage': 'soon'}, 'damage.schedule: entry'),
    ({'timing': 'fast'}, "timing: 'fast' is not one of"),
    ({'params_file': 'missing.yaml'}, 'cannot read config missing.yaml'),
    ({'duration': '5'}, 'duration:=... needs record:=FILE.csv'),
    ({'record': 'RECORD', 'duration': '-1'}, "duration: '-1' is not a positive number"),
    ({'record': 'RECORD', 'duration': 'inf'}, "duration: 'inf' is not a positive number"),
    ({'record': 'RECORD', 'mechanism': 'walk'}, "mechanism: 'walk'"),
    ({'record': 'RECORD', 'duration': '5', 'damage': '2:R2;7.5:'}, 'damage at t = 7.5 s comes after the last recorded'),
    ({'record': 'RECORD', 'duration': '5', 'damage': '5:R2'}, 'damage at t = 5 s comes after the last recorded'),
])
def test_a_bad_argument_ends_the_launch_with_the_reason_and_writes_nothing(launch_file, tmp_path, monkeypatch,
                                                                          given, message):
    monkeypatch.chdir(tmp_path)
    given = {k: str(tmp_path / 'out' / 'r.csv') if v == 'RECORD' else v for k, v in given.items()}
    with pytest.raises(RuntimeError, match=re.escape(f'hexapod.launch.py: {message}')):
        describe(launch_file, **given)
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize('existing', ['r.csv', 'r.params.yaml'])
def test_an_existing_record_is_never_overwritten(launch_file, tmp_path, existing):
    (tmp_path / existing).write_text('kept\n')
    with pytest.raises(RuntimeError, match='exists; name a new file'):
        describe(launch_file, record=str(tmp_path / 'r.csv'), mechanism='ahm')
    assert (tmp_path / existing).read_text() == 'kept\n' and len(list(tmp_path.iterdir())) == 1


def launch_ros_command(node, folder):
    """The command line launch_ros runs for a ``Node`` action."""
    command = [str(EXECUTABLES / node['executable']), *node.get('arguments', []), '--ros-args',
               '-r', f'__node:={node["name"]}']
    for k, entry in enumerate(node['parameters']):
        if isinstance(entry, dict):
            path = folder / f'launch_params_{node["name"]}_{k}.yaml'
            path.write_text(yaml.safe_dump({'/**': {'ros__parameters': entry}}))
            entry = path
        command += ['--params-file', str(entry)]
    return command


def test_the_described_nodes_run_a_recorded_ahm_run_with_its_damage_to_the_end(launch_file, tmp_path):
    record = tmp_path / 'run.csv'
    nodes = describe(launch_file, mechanism='ahm', damage='1:R2', record=str(record), duration='3')
    env = ros_env(new_domain())
    procs = {name: subprocess.Popen(launch_ros_command(node, tmp_path), env=env, stdout=subprocess.PIPE,
                                    stderr=subprocess.STDOUT, text=True) for name, node in nodes.items()}
    try:
        assert procs['hexapod_recorder'].wait(timeout=90) == 0   # on_exit: Shutdown ends the launch here
    finally:
        for proc in procs.values():
            proc.send_signal(signal.SIGINT)
        codes = {name: proc.wait(timeout=15) for name, proc in procs.items()}
    outputs = {name: proc.stdout.read() for name, proc in procs.items()}
    assert_stopped_cleanly(codes, outputs)
    assert not any('Traceback' in out for out in outputs.values()), outputs
    assert b'\r' not in record.read_bytes()                     # line ends as in the runner's CSV
    rows = list(csv.DictReader(record.open()))
    assert [round(float(r['t']), 6) for r in rows] == [round(0.1 * k, 6) for k in range(30)]
    assert [r['enabled_R2'] for r in rows] == ['1.0'] * 10 + ['0.0'] * 20   # from its step, as in-process
    assert {r['H_R'] for r in rows} == {'0.0'}                  # AHM: no receptor binds the hormone
    assert float(rows[-1]['H_C']) > 0
