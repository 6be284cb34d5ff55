"""Experiment cost: the closed loop against raw ``stepSimulation``, and the wall time of ``all``.

    python bench/experiment_speed.py [--seconds 20] [--chunk 1] [--mechanism iahm]
                                     [--all-durations 10,30] [--all-mechanisms ahm,iahm] [--jobs N]
                                     [--from-results results]

1. Overhead. One world on one physics client; the run is cut into triples of chunks A, R, B (each
   triple in a seeded random order):
   A = raw physics, the controller's targets set as motor commands untimed, then only the
   ``stepSimulation`` calls of one control step timed (the foot contacts the controller needs are
   read in between, untimed, so that A and R walk the same gait as B); R = the same plus, after every physics
   step, the two readouts the model needs (``getContactPoints`` for the foot contact averaged
   over the control step, MODEL.md §4; ``getJointStates`` for the joint power of the cost of
   transport), timed; B = one full closed-loop step (controller: CPGs + receptors + gland;
   ``World.step``: commands, physics, contact and power readout, observation; and the CSV row of
   the recording). Same robot, same gait, same simulated time, so B/A is what the closed loop adds
   to bare physics (target <= 1.15) and R/A the part of it that the readouts alone take. Printed
   as the ratio of the totals and as the median over the adjacent chunk pairs.
2. Wall time of ``all`` (the paper's 40 runs: walk 10 + damage 5 + 5 per mechanism, ahm and iahm)
   on ``--jobs`` processes at two short durations D1, D2 s per run, extrapolated along the line
   through them to 300 s per run (so the fixed per-run start-up is not scaled; labelled as an
   extrapolation), or measured at each duration given otherwise (``--all-durations 300``: the real
   one, about 6 min here). ``--from-results DIR`` also sums the measured per-run wall
   times of a finished full run.
"""
import argparse
import json
import os
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import pybullet as p

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from hexapod_hormone.core.config import load_config  # noqa: E402
from hexapod_hormone.experiments.closed_loop import ClosedLoop, Recording, record_row  # noqa: E402
from hexapod_hormone.experiments.runner import run_specs  # noqa: E402
from hexapod_hormone.experiments.scenarios import NOISE, build_runs  # noqa: E402

FULL_DURATION = 300.0


def _add_foot_contacts(world, contacts):
    """Add this physics step's foot normal forces into ``contacts``, as World._advance does."""
    for c in p.getContactPoints(world.robot, world.plane, physicsClientId=world.client):
        k = world._foot_slot.get(c[3])
        if k is not None:
            contacts[k] += c[9]


def _physics_chunk(loop, steps, readouts):
    """Seconds of ``steps`` control steps of bare physics (A), or of physics and the per-physics-step
    readouts (R), under the controller's targets (set untimed). The foot contacts are read after
    every physics step in both (untimed in A) and handed to the controller as World.step would, so
    that A and R walk the closed loop's gait."""
    world = loop.world
    cid, robot, index = world.client, world.robot, world._joint_index
    forces = world.max_force.tolist()
    gains = world._gains
    substeps = world.config.sim.substeps
    elapsed = 0.0
    for _ in range(steps):
        out = loop.controller.step(loop.observation.contacts, loop.enabled)
        command = [float(a) for a in out.targets.ravel()] + [0.0]
        p.setJointMotorControlArray(robot, index, p.POSITION_CONTROL, targetPositions=command,
                                    forces=forces, positionGains=gains, physicsClientId=cid)
        contacts = [0.0] * len(world._foot_links)
        for _ in range(substeps):
            t0 = time.perf_counter()
            p.stepSimulation(physicsClientId=cid)
            if readouts:
                _add_foot_contacts(world, contacts)
                p.getJointStates(robot, index, physicsClientId=cid)
            elapsed += time.perf_counter() - t0
            if not readouts:
                _add_foot_contacts(world, contacts)             # untimed in A
        world._contacts = np.array(contacts) / substeps         # untimed: keep the loop going
        world._step += 1
        loop.observation = world.observe()
    return elapsed


def overhead(mechanism, seconds, chunk):
    """(raw, raw + readouts, closed-loop) ms per simulated second, interleaved A/R/B on one world,
    and the B/A and R/A ratios of every adjacent triple of chunks."""
    config = load_config(overrides={**NOISE, 'mechanism': mechanism})
    loop = ClosedLoop(config)
    recording = Recording(config.control_period, loop.world.mass)
    per_chunk = max(1, round(chunk / config.control_period))
    chunks = max(1, round(seconds / config.control_period / per_chunk))
    def closed_chunk():
        t0 = time.perf_counter()
        for _ in range(per_chunk):                                  # B: full closed-loop step
            obs, out, enabled = loop.step()
            recording.rows.append(record_row(obs, out, enabled))
            recording.power.append(loop.observation.power)
        return time.perf_counter() - t0

    methods = {'A': lambda: _physics_chunk(loop, per_chunk, readouts=False),
               'R': lambda: _physics_chunk(loop, per_chunk, readouts=True), 'B': closed_chunk}
    order = np.random.default_rng(0)   # each triple in a shuffled order: a fixed A R B cycle lines up
    raw = readout = closed = 0.0       # with the gait's period and samples its phases unevenly
    ratios = []
    try:
        for _ in range(chunks):
            took = {name: methods[name]() for name in order.permutation(list(methods))}
            a, r, b = took['A'], took['R'], took['B']
            raw, readout, closed = raw + a, readout + r, closed + b
            ratios.append((b / a, r / a))
    finally:
        loop.close()
    ms = 1000 / (chunks * per_chunk * config.control_period)
    return raw * ms, readout * ms, closed * ms, np.array(ratios), config


def all_wall_time(duration, mechanisms, jobs):
    """Wall time (s) of ``all`` at ``duration`` s per run, and the number of runs."""
    specs = build_runs('all', mechanisms, duration=duration, damage_at=min(90.0, duration / 2))
    with tempfile.TemporaryDirectory() as out:
        t0 = time.perf_counter()
        _, _, failed = run_specs(specs, out, jobs, progress=False)
        wall = time.perf_counter() - t0
        if failed:      # a run that fails early would make "all" look faster than it is
            raise RuntimeError(f'{len(failed)} of {len(specs)} runs failed, e.g. {failed[0][0]}: {failed[0][1]}')
        per_run = [json.loads(f.read_text())['wall_time'] for f in Path(out).rglob('seed_*.json')]
    return wall, len(specs), per_run


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--seconds', type=float, default=20.0, help='simulated seconds per method (part 1)')
    parser.add_argument('--chunk', type=float, default=1.0, help='simulated seconds per A or B chunk')
    parser.add_argument('--mechanism', default='iahm', help='mechanism of part 1')
    parser.add_argument('--all-durations', default='10,30',
                        help='s per run of "all", comma-separated: two short ones are measured and extrapolated to '
                             '300 s, any other list is measured only (300: the real one; "" skips part 2)')
    parser.add_argument('--all-mechanisms', default='ahm,iahm', help='mechanisms of "all" (40 runs for ahm,iahm)')
    parser.add_argument('--jobs', type=int, default=os.cpu_count() or 1)
    parser.add_argument('--from-results', type=Path, default=None, help='a finished full run to sum up')
    args = parser.parse_args(argv)
    try:
        durations = [float(d) for d in args.all_durations.split(',')] if args.all_durations else []
        if durations and (len(set(durations)) != len(durations) or min(durations) <= 0):
            raise ValueError
    except ValueError:
        parser.error(f'--all-durations {args.all_durations}: distinct positive durations, e.g. 10,30')

    raw_ms, readout_ms, closed_ms, ratios, config = overhead(args.mechanism, args.seconds, args.chunk)
    print(f'[1] {args.mechanism}, physics step {config.physics_dt * 1000:.3f} ms ({config.sim.substeps} substeps '
          f'per 0.1 s control step), {args.seconds:g} s simulated per method, A/R/B chunks of {args.chunk:g} s')
    print(f'    raw stepSimulation     {raw_ms:7.1f} ms per simulated s')
    print(f'    + per-step readouts    {readout_ms:7.1f} ms per simulated s   (contacts and joint states only)')
    print(f'    closed loop + record   {closed_ms:7.1f} ms per simulated s')
    print(f'    ratio closed/raw       {closed_ms / raw_ms:7.3f}   (target <= 1.15; total B time / total A time)')
    print(f'    ratio readouts/raw     {readout_ms / raw_ms:7.3f}   (the part of it the two readouts take)')
    q1, median, q3 = np.percentile(ratios[:, 0], [25, 50, 75])
    print(f'    median of {len(ratios)} A/B pairs {median:7.3f}   (quartiles {q1:.3f}-{q3:.3f}; a burst of load '
          f'on the host moves one pair, not the median); R/A {np.median(ratios[:, 1]):.3f}')
    print(f'    => one {FULL_DURATION:g} s run: {closed_ms * FULL_DURATION / 1000:.1f} s of closed loop '
          f'({raw_ms * FULL_DURATION / 1000:.1f} s of it bare physics)')

    if args.all_durations:
        mechanisms = tuple(args.all_mechanisms.split(','))
        measured = [all_wall_time(d, mechanisms, args.jobs) for d in durations]
        for d, (w, n, r) in zip(durations, measured):
            print(f'[2] "all" ({"+".join(mechanisms)}): {n} runs x {d:g} s on {args.jobs} processes: wall {w:.1f} s '
                  f'measured (mean {sum(r) / len(r):.2f} s per run in its worker)')
        if len(durations) == 2 and FULL_DURATION not in durations:
            (d1, d2), (w1, w2) = durations, [w for w, _, _ in measured]
            full = w1 + (w2 - w1) * (FULL_DURATION - d1) / (d2 - d1)
            print(f'    EXTRAPOLATED along the line through these two to {measured[0][1]} runs x '
                  f'{FULL_DURATION:g} s: ~{full:.0f} s = {full / 60:.1f} min (aim <= 90 s; an estimate: '
                  f'--all-durations {FULL_DURATION:g} measures it)')
    if args.from_results is not None:
        docs = [json.loads(f.read_text()) for f in args.from_results.rglob('seed_*.json')]
        docs = [d for d in docs if d['duration'] == FULL_DURATION and not d['scenario'].startswith('sweep/')]
        if docs:
            total = sum(d['wall_time'] for d in docs)
            print(f'[3] measured in {args.from_results}: {len(docs)} full {FULL_DURATION:g} s runs, '
                  f'{total / len(docs):.1f} s per run in its worker, {total:.0f} s of worker time in all')
    return 0


if __name__ == '__main__':
    sys.exit(main())
