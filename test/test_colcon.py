"""The ROS install path: ``colcon build`` of this package, then the executables that ``ros2 run``
would find (``<prefix>/lib/hexapod_hormone/<exe>``) started with ``--ros-args``."""
import signal
import subprocess

import pytest
from rcl_interfaces.srv import GetParameters

from graph_harness import COLCON, ROOT, Probe, assert_stopped_cleanly, new_domain, ros_env

EXECUTABLES = ('sim_node', 'cpg_node', 'hormone_node', 'damage_injector', 'recorder', 'experiments')


@pytest.fixture(scope='module')
def install(tmp_path_factory):
    base = tmp_path_factory.mktemp('colcon')
    result = subprocess.run([str(COLCON), '--log-base', str(base / 'log'), 'build',
                             '--base-paths', str(ROOT), '--build-base', str(base / 'build'),
                             '--install-base', str(base / 'install')],
                            cwd=base, capture_output=True, text=True, timeout=300)
    assert result.returncode == 0, result.stdout + result.stderr
    return base / 'install'


def test_colcon_installs_index_marker_share_files_and_every_executable(install):
    prefix = install / 'hexapod_hormone'
    assert (prefix / 'share/ament_index/resource_index/packages/hexapod_hormone').is_file()
    share = prefix / 'share/hexapod_hormone'
    assert '<build_type>ament_python</build_type>' in (share / 'package.xml').read_text()
    assert {p.name for p in (share / 'urdf').iterdir()} == {p.name for p in (ROOT / 'urdf').glob('*.urdf')}
    assert (share / 'config/hexapod.yaml').read_text() == (ROOT / 'config/hexapod.yaml').read_text()
    assert (share / 'scripts/launch.sh').is_file()
    assert (share / 'launch/hexapod.launch.py').read_text() == (ROOT / 'launch/hexapod.launch.py').read_text()
    for exe in EXECUTABLES:
        assert (prefix / 'lib/hexapod_hormone' / exe).stat().st_mode & 0o111, exe


def start(install, exe, *ros_args, domain):
    """Run an installed executable in an environment made by the install's setup.bash."""
    script = (f'source {install}/setup.bash && exec {install}/hexapod_hormone/lib/hexapod_hormone/{exe} '
              + ' '.join(ros_args))
    return subprocess.Popen(['bash', '-c', script], env=ros_env(domain), stdout=subprocess.PIPE,
                            stderr=subprocess.STDOUT, text=True)


def test_installed_executables_start_nodes_with_remaps_and_parameters(install, tmp_path):
    domain = new_domain()
    params = install / 'hexapod_hormone/share/hexapod_hormone/config/hexapod.yaml'
    leg_file = tmp_path / 'leg.yaml'   # what launch_ros writes for Node(parameters=[{'leg': 'L3'}])
    leg_file.write_text('/**:\n  ros__parameters:\n    leg: L3\n')
    procs = [
        start(install, 'sim_node', '--ros-args', '--params-file', str(params), '-r', '/hexapod/odom:=/test/odom',
              domain=domain),
        start(install, 'cpg_node', '--ros-args', '--params-file', str(params), '-p', 'leg:=R2',
              '-p', 'mechanism:=ahm', domain=domain),
        start(install, 'hormone_node', '--ros-args', '--params-file', str(params), '-r', '__node:=gland_two',
              domain=domain),
        start(install, 'damage_injector', '--ros-args', '--params-file', str(params), '-p', 'damage.mode:=limp',
              domain=domain),
        start(install, 'cpg_node', '--ros-args', '--params-file', str(params), '--params-file', str(leg_file),
              domain=domain),
    ]
    probe = Probe(domain)
    try:
        wanted = {'hexapod_sim', 'cpg_R2', 'gland_two', 'damage_injector', 'cpg_L3'}
        assert probe.spin_until(lambda: wanted <= set(probe.node.get_node_names()), timeout=60)
        assert probe.spin_until(lambda: '/test/odom' in probe.topics(), timeout=10)
        values = probe.call(GetParameters, '/cpg_R2/get_parameters',
                            GetParameters.Request(names=['leg', 'mechanism', 'use_sim_time', 'hormone.mi_gain'])).values
        assert [values[0].string_value, values[1].string_value, values[2].bool_value, values[3].double_value] == \
            ['R2', 'ahm', True, 0.17]
        mode = probe.call(GetParameters, '/damage_injector/get_parameters',
                          GetParameters.Request(names=['damage.mode'])).values[0]
        assert mode.string_value == 'limp'
    finally:
        probe.close()
        for proc in procs:
            proc.send_signal(signal.SIGINT)
        codes = [proc.wait(timeout=15) for proc in procs]
    outputs = [proc.stdout.read() for proc in procs]
    assert len(codes) == 5
    assert_stopped_cleanly(dict(enumerate(codes)), dict(enumerate(outputs)))
    assert not any('Traceback' in out for out in outputs), outputs


@pytest.mark.parametrize('exe,args,message', [
    ('cpg_node', ['-p', 'leg:=R7'], "parameter leg: 'R7' is not one of L1, L2, L3, R1, R2, R3"),
    ('cpg_node', [], "parameter leg: '' is not one of"),
    ('sim_node', ['-p', 'sim.substeps:=0'], 'sim.substeps'),
    ('hormone_node', ['-p', 'hormone.decay_convention:=linear'], "not one of clearance, retention"),
    ('damage_injector', ['-p', 'damage.schedule:=soon'], 'damage.schedule'),
    ('hormone_node', ['-p', 'hormone.gama:=0.1'], 'unknown parameter(s) hormone.gama'),
    ('sim_node', ['-p', 'gui:=true'], 'the PyBullet window needs an X display and DISPLAY is not set'),
    # README's pattern: a -p after the parameters file wins over it
    ('sim_node', ['--params-file', str(ROOT / 'config' / 'hexapod.yaml'), '-p', 'gui:=true'],
     'the PyBullet window needs an X display and DISPLAY is not set'),
])
def test_installed_executable_refuses_bad_parameters_with_exit_code_2(install, exe, args, message, monkeypatch):
    monkeypatch.delenv('DISPLAY', raising=False)   # without a display PyBullet's GUI ended the process
    proc = start(install, exe, '--ros-args', *args, domain=new_domain())
    out, _ = proc.communicate(timeout=60)
    assert proc.returncode == 2 and message in out, out
    assert 'Traceback' not in out


def test_installed_launch_script_runs_the_installed_graph(install, tmp_path):
    script = (f'source {install}/setup.bash && cd {tmp_path} && '
              f'{install}/hexapod_hormone/share/hexapod_hormone/scripts/launch.sh --duration 2 --damage 1:R2')
    result = subprocess.run(['bash', '-c', script], env=ros_env(new_domain()), capture_output=True, text=True,
                            timeout=120)
    assert result.returncode == 0, result.stdout + result.stderr
    (run,) = (tmp_path / 'runs').iterdir()
    lines = (run / 'record.csv').read_text().splitlines()
    assert len(lines) == 1 + 20 and lines[-1].startswith('1.9,')   # t < 2 s, as the runner
    assert (run / 'summary.png').is_file()
    assert f'executables from {install}/hexapod_hormone/lib/hexapod_hormone' in result.stdout


def test_installed_launch_script_without_the_workspace_sourced_says_so(install, tmp_path):
    """From an install, launch.sh has no checkout to set up: it used to run the installed setup.sh,
    whose inputs are not installed, and fail with cat errors."""
    env = {k: v for k, v in ros_env(new_domain()).items() if k not in ('AMENT_PREFIX_PATH', 'COLCON_PREFIX_PATH')}
    result = subprocess.run([str(install / 'hexapod_hormone/share/hexapod_hormone/scripts/launch.sh'), '--duration', '2'],
                            cwd=tmp_path, env=env, capture_output=True, text=True, timeout=60)
    assert result.returncode == 2, result.stdout + result.stderr
    assert "no hexapod_hormone executables found: source the workspace's install/setup.bash first" in result.stderr
    assert not list(tmp_path.iterdir())
