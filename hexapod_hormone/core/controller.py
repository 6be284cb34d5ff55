"""The controller of one leg and of the whole robot, shared by the ROS nodes and the runner.

Order of one control step t (MODEL.md §8, "pair each command with the contact it produced"):
1. the gland takes the contacts measured while commands t-1 were applied, the CTr pre-motor
   commands of targets t-1 and the receptors bound at t-1, and gives H_C(t);
2. each leg's receptor binds (or holds) and gives MI_i(t); its CPG steps and gives targets t.
The ROS graph splits exactly this between ``hormone_node`` (1) and six ``cpg_node`` (2).
"""
from dataclasses import dataclass

import numpy as np

from .cpg import LegCpg, ctr_premotor
from .hormone import HormoneGland
from .legs import LEGS
from .receptors import Receptor


class LegController:
    """One leg: its receptor (sample-and-hold MI) and its CPG. Tripod: constant MI, no receptor."""

    def __init__(self, leg, config):
        self.leg = leg
        self.config = config
        self.tripod = config.mechanism == 'tripod'
        self.reset()

    def reset(self):
        """Back to the initial CPG state and MI_i(0)."""
        self.cpg = LegCpg(self.leg, self.config.cpg, tripod=self.tripod)
        self.receptor = Receptor(self.leg, self.config.receptor_schedule, self.config.receptors.slot_steps,
                                 self.config.hormone)
        if self.tripod:
            self.receptor.frequency_input = self.config.tripod.frequency_input

    def step(self, step, concentration):
        """MI_i(step) from H_C(step), then one CPG step; returns joint targets (TC, CTr, FTi) rad."""
        if not self.tripod:
            self.receptor.update(step, concentration)
        return self.cpg.step(self.receptor.frequency_input)

    @property
    def frequency_input(self):
        return self.receptor.frequency_input

    @property
    def bound(self):
        return self.receptor.bound


@dataclass(frozen=True)
class ControlOutput:
    """What one control step of the whole controller produced."""

    step: int
    targets: np.ndarray           # (6, 3) rad
    concentration: float          # H_C(t)
    stimulus: float               # H_G(t)
    binding: float                # H_R(t)
    frequency_inputs: np.ndarray  # (6,) MI_i(t)
    receptors: np.ndarray         # (6,) bool, bound at t


class Controller:
    """Six leg controllers and the gland, stepped in the order of the module docstring."""

    def __init__(self, config):
        self.config = config
        self.gland = HormoneGland(config.hormone, config.mechanism)
        self.legs = [LegController(leg, config) for leg in LEGS]
        self.reset()

    def reset(self):
        """Back to step 0: initial CPG states, H_C(0) = 0, no previous command."""
        self.gland.reset()
        for leg in self.legs:
            leg.reset()
        self.step_count = 0
        self._last_ctr = None
        self._last_receptors = None

    def step(self, contacts, enabled=None):
        """One control step from the contacts measured under the previous targets."""
        concentration = self.gland.update(contacts, self._last_ctr, self._last_receptors, enabled)
        targets = np.array([leg.step(self.step_count, concentration) for leg in self.legs])
        receptors = np.array([leg.bound for leg in self.legs])
        out = ControlOutput(self.step_count, targets, concentration, self.gland.stimulus, self.gland.binding,
                            np.array([leg.frequency_input for leg in self.legs]), receptors)
        self._last_ctr = ctr_premotor(targets[:, 1], self.config.cpg.mapping)
        self._last_receptors = receptors
        self.step_count += 1
        return out
