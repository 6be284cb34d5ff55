"""Benchmark of the ROS graph (headless), measured in one run:

- lock-step real-time factor of the nine nodes (sim, six CPGs, gland, damage injector) over
  --seconds of sim time (target >= 10, aim 20), from /clock samples that a probe takes only at the
  start, the end and a few times between (no standing extra reader); run with the shipped
  parameters, then with ``cpu_idle_poll:=never`` (idle CPUs left to halt), then shipped again, and
  the ratio of the two shipped runs' mean to the other (see hexapod_hormone/nodes/idle_poll.py); the same with
  scripts/launch.sh's recorder attached (it subscribes to 28 topics), from two /clock samples
  taken once the record has its first row and once it reaches 90 % of the run, with how far the
  record then trailed /clock (a recorder that falls behind would make its rows' pace the wrong
  measure) and the time from the last row to launch.sh's exit (stopping the nodes, the summary
  PNG); and the in-process closed loop over the same sim time with the sim node's World (no
  joint-power readout, which no topic carries), so the ratio is the graph's overhead alone;
- real-time mode tick lateness p50 / p99 (target p99 <= 5 ms), from the sim node's own log;
- total resident memory (RSS) of the graph's processes (target <= 1.5 GB).

Usage: .venv/bin/python bench/graph_rtf.py [--seconds 60] [--realtime-seconds 20]
"""
import argparse
import os
import re
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / 'test'))
from graph_harness import EXECUTABLES, Graph, Probe, ros_env  # noqa: E402
from rclpy.qos import QoSProfile, ReliabilityPolicy  # noqa: E402
from rosgraph_msgs.msg import Clock  # noqa: E402

from hexapod_hormone.core.config import load_config  # noqa: E402
from hexapod_hormone.core.legs import LEGS  # noqa: E402
from hexapod_hormone.experiments.closed_loop import ClosedLoop  # noqa: E402
from hexapod_hormone.nodes import idle_poll  # noqa: E402
from hexapod_hormone.sim.world import World  # noqa: E402


def rss_mb(pids):
    total = 0
    for pid in pids:
        try:
            with open(f'/proc/{pid}/status') as f:
                total += next(int(line.split()[1]) for line in f if line.startswith('VmRSS:'))
        except (OSError, StopIteration):   # the process ended meanwhile
            pass
    return total / 1024


def sim_seconds(record):
    """Sim time of the last complete row of a record being written (0 before the first row)."""
    try:
        with open(record, 'rb') as f:
            f.seek(max(f.seek(0, os.SEEK_END) - 2048, 0))
            lines = f.read().decode(errors='replace').split('\n')
    except FileNotFoundError:
        return 0.0
    rows = [line for line in lines[:-1] if line[:1].isdigit()]   # what follows the last newline may be half written
    return float(rows[-1].split(',')[0]) if rows else 0.0


def graph_run(out, seconds, timing):
    """Run launch.sh's graph for ``seconds`` of sim time. Returns (real-time factor between the
    /clock samples taken once the record has its first row and once it reaches 90 % of the run,
    s the record trailed /clock at the second, s from the last row to launch.sh's exit, peak RSS
    MB, the graph)."""
    graph = Graph(out, '--duration', str(seconds), '--damage', 'none', '--timing', timing,
                  domain=int(os.environ.get('ROS_DOMAIN_ID', '0')) + (7 if timing == 'lockstep' else 8))
    record, peak, polls, first, last, last_row = out / 'record.csv', 0.0, 0, None, None, (0.0, None)
    probe = None
    try:
        probe = Probe(graph.domain)
        while graph.proc.poll() is None:
            t = sim_seconds(record)
            if t > last_row[0]:
                last_row = (t, time.monotonic())
            if t > 0 and first is None:
                first = clock_sample(probe)
            elif first is not None and last is None and t >= 0.9 * seconds:
                last = clock_sample(probe)
                lag = last[1] - sim_seconds(record)
            if polls % 20 == 0:   # once a second: pgrep forks (5 ms of CPU), the graph is what is timed
                peak = max(peak, rss_mb(graph.children()))
            polls += 1
            time.sleep(0.05)
    except BaseException:   # launch.sh runs in its own session: a Ctrl-C here does not reach it
        graph.kill()
        raise
    finally:
        if probe is not None:
            probe.close()
    graph.wait(timeout=30)
    if last is None:
        raise RuntimeError(f'{timing} graph: no /clock sample near the end of the record; see {out}/logs')
    rtf = (last[1] - first[1]) / (last[0] - first[0])
    return rtf, lag, time.monotonic() - last_row[1], peak, graph


def clock_sample(probe, after=0.0, timeout=120.0):
    """(arrival time, sim time) of the first /clock sample past ``after`` s, read by a subscription
    that exists only meanwhile: a standing one would add a reader, and its CPU, to every step."""
    got = []

    def on_clock(msg):
        t = msg.clock.sec + msg.clock.nanosec * 1e-9
        if t > after and not got:
            got.append((time.monotonic(), t))
    qos = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE)
    sub = probe.node.create_subscription(Clock, '/clock', on_clock, qos)
    try:
        if not probe.spin_until(lambda: got, timeout):
            raise RuntimeError(f'no /clock past {after} s within {timeout} s')
        return got[0]
    finally:
        probe.node.destroy_subscription(sub)


def nine_nodes(seconds, domain, sim_args=()):
    """Start the nine nodes with the shipped parameters (and ``sim_args`` for the sim node); returns
    (RTF from /clock, peak RSS MB, the CPU wake-up latency limit in effect meanwhile in us, or None
    if it cannot be read)."""
    params = str(ROOT / 'config' / 'hexapod.yaml')
    commands = [['sim_node', *sim_args], *[['cpg_node', '-p', f'leg:={leg}'] for leg in LEGS],
                ['hormone_node'], ['damage_injector']]
    procs, probe = [], None
    try:
        for c in commands:
            procs.append(subprocess.Popen([str(EXECUTABLES / c[0]), '--ros-args', '--params-file', params, *c[1:]],
                                          env=ros_env(domain), stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL))
        probe = Probe(domain)
        wall0, sim0 = clock_sample(probe, after=1.0)
        wall1, sim1 = wall0, sim0
        while sim1 < sim0 + seconds:  # sleep towards the end at the rate seen so far, then look
            rate = (sim1 - sim0) / (wall1 - wall0) if sim1 > sim0 else 5.0
            time.sleep(min(max((sim0 + seconds - sim1) / rate, 0.2), 10.0))
            wall1, sim1 = clock_sample(probe)
        rtf = (sim1 - sim0) / (wall1 - wall0)
        peak = rss_mb([p.pid for p in procs])
        latency = idle_poll.current_limit()
    finally:
        if probe is not None:
            probe.close()
        for p in procs:
            p.terminate()
        for p in procs:
            try:
                p.wait(timeout=10)
            except subprocess.TimeoutExpired:
                p.kill()
                p.wait()
    return rtf, peak, latency


def _limit(microseconds):
    if microseconds is None:
        return f'unknown ({idle_poll.DEVICE} needs root to read)'
    return 'none' if microseconds >= idle_poll.NO_LIMIT_US else f'{microseconds} us'


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument('--seconds', type=float, default=60.0)
    parser.add_argument('--realtime-seconds', type=float, default=20.0)
    options = parser.parse_args()
    os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    domain = int(os.environ.get('ROS_DOMAIN_ID', '0')) + 5
    with tempfile.TemporaryDirectory() as tmp:
        nine_rtf, nine_rss, latency = nine_nodes(options.seconds, domain)
        halting_rtf, _, halting_latency = nine_nodes(options.seconds, domain, ('-p', 'cpu_idle_poll:=never'))
        again_rtf, _, _ = nine_nodes(options.seconds, domain)
        graph_rtf, lag, tail, peak, _ = graph_run(Path(tmp) / 'lockstep', options.seconds, 'lockstep')
        config = load_config()   # the sim node's World: no joint-power readout (no topic carries it)
        loop = ClosedLoop(config, world=World(config, measure_power=False))
        start = time.perf_counter()
        loop.run(options.seconds)
        in_process = (time.perf_counter() - start) / options.seconds
        loop.close()
        _, _, _, rt_peak, rt_graph = graph_run(Path(tmp) / 'realtime', options.realtime_seconds, 'realtime')
        late = re.search(r'tick lateness over (\d+) ticks: p50 ([\d.]+) ms, p99 ([\d.]+) ms, max ([\d.]+) ms; '
                         r'(\d+) periods missed',
                         rt_graph.log('hexapod_sim'))
    print(f'lock-step, nine nodes:      {options.seconds:.0f} s sim, RTF {nine_rtf:.1f} (target >= 10, aim 20)')
    print(f'  cpu_idle_poll:=never (idle CPUs halt), between two runs with the shipped parameters: RTF '
          f'{halting_rtf:.1f}, against {nine_rtf:.1f} and {again_rtf:.1f}: shipped / never = '
          f'{(nine_rtf + again_rtf) / 2 / halting_rtf:.2f} (CPU latency limit in effect: {_limit(latency)} shipped, '
          f'{_limit(halting_latency)} never)')
    print(f'lock-step, launch.sh graph: RTF {graph_rtf:.1f} (nine nodes + recorder, /clock from the first recorded row '
          f'to 90 %; the record then trailed /clock by {lag:.1f} s; {tail:.1f} s from the last row to the end: '
          'stopping the nodes, drawing the summary)')
    print(f'in-process loop:            RTF {1 / in_process:.1f}; nine-node graph / in-process wall time = '
          f'{(1 / nine_rtf) / in_process:.2f}')
    if late:
        print(f'real-time ticks:   {late[1]} ticks, lateness p50 {late[2]} ms, p99 {late[3]} ms, '
              f'max {late[4]} ms (target p99 <= 5 ms); {late[5]} periods missed (a stall longer than a period)')
    else:
        print('real-time ticks:   lateness summary not found in the sim log')
    print(f'memory:            total RSS of the nine nodes {nine_rss:.0f} MB (target <= 1536); '
          f'launch.sh graph peak {max(peak, rt_peak):.0f} MB')


if __name__ == '__main__':
    main()
