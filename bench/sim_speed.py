"""Simulation cost: raw ``stepSimulation`` against ``World.step`` on the walking hexapod.

    python bench/sim_speed.py [--seconds 40] [--chunk 1] [--set sim.solver_iterations=20 ...]

One world walks a tripod gait at constant MI; the run is cut into triples of chunks, each triple
in a seeded random order (a fixed cycle would sample the gait's phases unevenly), of A, the bare
physics steps (motor commands set untimed, then only ``stepSimulation`` timed),
B, ``World.step`` as the experiment runner uses it (commands, physics, contact and joint-power
readout after every physics step, observation) and C, ``World.step`` with commands and contact
readout but no joint-power readout (``World(measure_power=False)``, as the sim node uses it). All
see the same robot in the same gait on the same physics client, so B/A and C/A are the world's
overhead, printed as the ratio of the totals and as the median over the triples.
"""
import argparse
import sys
import time
from pathlib import Path

import numpy as np
import pybullet as p

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from hexapod_hormone.core.config import load_config  # noqa: E402
from hexapod_hormone.core.cpg import LegCpg  # noqa: E402
from hexapod_hormone.core.legs import LEGS  # noqa: E402
from hexapod_hormone.sim.world import World  # noqa: E402


def _parse_set(items):
    overrides = {}
    for item in items:
        key, sep, text = item.partition('=')
        if not sep:
            raise SystemExit(f'--set {item!r}: expected KEY=VALUE')
        value = {'true': True, 'false': False}.get(text.lower(), text)
        if isinstance(value, str):
            for kind in (int, float):
                try:
                    value = kind(text)
                    break
                except ValueError:
                    pass
        overrides[key] = value
    return overrides


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--seconds', type=float, default=40.0, help='simulated seconds per method')
    parser.add_argument('--chunk', type=float, default=1.0, help='simulated seconds per A, B or C chunk')
    parser.add_argument('--mi', type=float, default=0.1, help='constant frequency input of the gait')
    parser.add_argument('--set', nargs='*', default=[], metavar='KEY=VALUE', help='config overrides')
    args = parser.parse_args(argv)
    config = load_config(overrides=_parse_set(args.set))
    steps_per_chunk = max(1, round(args.chunk / config.control_period))
    chunks = max(1, round(args.seconds / config.control_period / steps_per_chunk))
    sim = config.sim
    with World(config) as world:
        cpgs = [LegCpg(leg, config.cpg, tripod=True) for leg in LEGS]
        cid, robot, index = world.client, world.robot, world._joint_index
        forces = world.max_force.tolist()
        gains = world._gains

        def bare():                                                # A: bare physics steps
            elapsed = 0.0
            for _ in range(steps_per_chunk):
                targets = [c.step(args.mi) for c in cpgs]
                command = [float(a) for row in targets for a in row] + [0.0]
                p.setJointMotorControlArray(robot, index, p.POSITION_CONTROL, targetPositions=command,
                                            forces=forces, positionGains=gains, physicsClientId=cid)
                t0 = time.perf_counter()
                for _ in range(sim.substeps):
                    p.stepSimulation(physicsClientId=cid)
                elapsed += time.perf_counter() - t0
            return elapsed

        def wrapped(measure_power):                                # B (power) and C: World.step
            world._measure_power = measure_power
            elapsed = 0.0
            for _ in range(steps_per_chunk):
                targets = [c.step(args.mi) for c in cpgs]
                t0 = time.perf_counter()
                world.step(targets)
                elapsed += time.perf_counter() - t0
            return elapsed

        methods = (bare, lambda: wrapped(True), lambda: wrapped(False))
        times = np.zeros((chunks, 3))                              # columns A, B, C
        order = np.random.default_rng(0)
        x0 = world.observe().position[0]
        for k in range(chunks):
            for m in order.permutation(3):
                times[k, m] = methods[m]()
        simulated = chunks * steps_per_chunk * config.control_period
        distance = world.observe().position[0] - x0
    raw, world_time, contact_time = times.sum(axis=0)
    median_b, median_c = np.median(times[:, 1] / times[:, 0]), np.median(times[:, 2] / times[:, 0])
    raw_ms, world_ms, contact_ms = (1000 * t / simulated for t in (raw, world_time, contact_time))
    print(f'physics step {config.physics_dt * 1000:.3f} ms ({sim.substeps} substeps), solver iterations '
          f'{sim.solver_iterations}, merge_fixed_links {sim.merge_fixed_links}, '
          f'foot_stiffness {sim.foot_stiffness:g}')
    print(f'simulated {simulated:.1f} s per method in {chunks} chunk triples in shuffled order; '
          f'walked {distance:.3f} m in {3 * simulated:.1f} s (tripod, MI {args.mi})')
    print(f'A raw stepSimulation          : {raw_ms:7.1f} ms per simulated s '
          f'({raw_ms / (1 / config.physics_dt):.3f} ms per physics step)')
    print(f'B World.step, contacts + power: {world_ms:7.1f} ms per simulated s')
    print(f'C World.step, contacts only   : {contact_ms:7.1f} ms per simulated s')
    print(f'ratio B/A (runner\'s World)    : {world_ms / raw_ms:7.3f}  (median of the triples {median_b:.3f})')
    print(f'ratio C/A (commands + contacts): {contact_ms / raw_ms:7.3f}  (median {median_c:.3f}; target <= 1.10)')
    print(f'real-time factor              : {1000 / world_ms:7.1f} x (B), {1000 / contact_ms:.1f} x (C)')
    return 0


if __name__ == '__main__':
    sys.exit(main())
