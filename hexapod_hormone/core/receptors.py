"""Hormone receptors: which legs bind the hormone at each control step (MODEL.md §4).

``always`` (AHM): every receptor bound at every step. ``round_robin`` (iAHM default): slot
k = floor(t / slot_steps) mod 6 in the order L1 L2 L3 R1 R2 R3, only that leg bound.
``staggered`` (option): leg i bound from step slot_steps*i on, then always.
A leg's frequency input is updated only while its receptor is bound (sample-and-hold).
"""
from .hormone import frequency_input
from .legs import LEGS, NUM_LEGS, leg_index

SCHEDULES = ('always', 'round_robin', 'staggered')


def receptor_bound(schedule, slot_steps, leg, step):
    """Whether ``leg``'s receptor is bound at control step ``step`` under ``schedule``."""
    if schedule == 'always':
        return True
    i = leg_index(leg)
    if schedule == 'round_robin':
        return (step // slot_steps) % NUM_LEGS == i
    if schedule == 'staggered':
        return step >= slot_steps * i
    raise ValueError(f'unknown receptor schedule {schedule!r}; expected one of {", ".join(SCHEDULES)}')


def bound_legs(schedule, slot_steps, step):
    """Receptor states of all legs (LEGS order) at ``step``."""
    return tuple(receptor_bound(schedule, slot_steps, leg, step) for leg in LEGS)


class Receptor:
    """One leg's receptor with sample-and-hold of its frequency input MI_i.

    MI_i(t) = Eq. 4 of H_C(t) while bound, else MI_i(t-1); MI_i(0) = Eq. 4 of 0 (= 0.02).
    """

    def __init__(self, leg, schedule, slot_steps, hormone_config):
        self.leg, self.schedule, self.slot_steps = leg, schedule, slot_steps
        self.hormone_config = hormone_config
        self.frequency_input = frequency_input(0.0, hormone_config)
        self.bound = False

    def update(self, step, concentration):
        """Bind (or not) at ``step``; returns the leg's frequency input MI_i(step)."""
        self.bound = receptor_bound(self.schedule, self.slot_steps, self.leg, step)
        if self.bound:
            self.frequency_input = frequency_input(concentration, self.hormone_config)
        return self.frequency_input
