"""The in-process closed loop: six leg controllers + gland (core) and the PyBullet world (sim).

One control step k: apply the damage schedule at t_k; the controller turns the contacts measured
under targets k-1 into targets k (core/controller.py); the world applies them for one control
period. The ROS graph in lock-step mode runs exactly this sequence across processes.
"""
from dataclasses import dataclass, field

import numpy as np

from ..core.config import parse_schedule
from ..core.controller import Controller
from ..core.legs import LEGS
from ..core.record import COLUMNS, make_row

@dataclass
class Recording:
    """Rows of :data:`COLUMNS` at the control rate, plus the joint power for cost of transport."""

    control_period: float
    mass: float
    rows: list = field(default_factory=list)
    power: list = field(default_factory=list)

    def array(self):
        """(n, len(COLUMNS)) float array."""
        return np.array(self.rows, dtype=float).reshape(-1, len(COLUMNS))


def record_row(obs, out, enabled):
    """One CSV row from an observation at t_k and the controller output of step k."""
    return make_row(obs.t, obs.position, obs.rpy, out.concentration, out.stimulus, out.binding,
                    out.frequency_inputs, obs.contacts, out.receptors, enabled)


class ClosedLoop:
    """Controller + world, stepped one control period at a time.

    ``world`` defaults to a new :class:`hexapod_hormone.sim.world.World` for ``config``.
    """

    def __init__(self, config, world=None):
        if world is None:
            from ..sim.world import World
            world = World(config)
        self.config = config
        self.world = world
        self.controller = Controller(config)
        self.schedule = parse_schedule(config.damage.schedule)
        self.reset()

    def reset(self):
        """Robot to its start pose, controller to step 0, no leg disabled."""
        self.observation = self.world.reset()
        self.controller.reset()
        self._next_event = 0
        return self.observation

    @property
    def enabled(self):
        disabled = self.world.disabled
        return np.array([leg not in disabled for leg in LEGS])

    def _apply_schedule(self, t):
        while self._next_event < len(self.schedule) and t >= self.schedule[self._next_event][0] - 1e-9:
            self.world.set_disabled(self.schedule[self._next_event][1])
            self._next_event += 1

    def step(self):
        """One control step; returns (observation at t_k, controller output k, enabled at t_k)."""
        obs = self.observation
        self._apply_schedule(obs.t)
        enabled = self.enabled
        out = self.controller.step(obs.contacts, enabled)
        self.observation = self.world.step(out.targets)
        return obs, out, enabled

    def run(self, duration, recording=None, on_step=None):
        """Run ``duration`` seconds from the current state; returns the :class:`Recording`."""
        recording = recording or Recording(self.config.control_period, self.world.mass)
        steps = int(round(duration / self.config.control_period))
        for _ in range(steps):
            obs, out, enabled = self.step()
            recording.rows.append(record_row(obs, out, enabled))
            recording.power.append(self.observation.power)
            if on_step is not None:
                on_step(obs, out)
        return recording

    def close(self):
        self.world.close()
