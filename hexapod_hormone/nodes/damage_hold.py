"""The lock-step hold at scheduled damage, shared by the simulator and the gland.

In the in-process runner ``damage.schedule`` changes the disabled legs at the start of step k,
before the gland masks that step's contacts and before the world applies that step's commands.
Over the graph the damage injector reacts to ``/clock`` and its ``enabled`` samples reach the
simulator and the gland a little later, each on its own path. So both nodes read the (read-only)
schedule too and, at a step where it changes the disabled legs, hold that step until their own
``enabled`` samples show the change, or until ``WAIT_S`` has passed (no injector running).
"""
import time

from ..core.config import parse_schedule
from .interface import DAMAGE_NODE

WAIT_S = 2.0
TIME_TOLERANCE = 1e-9   # s: an entry at T is due at a step whose time is T within round-off (as the runner)


def take_due(entries, start, t):
    """(index after the entries due by ``t``, the disabled legs the last of them sets, or None)."""
    required = None
    while start < len(entries) and t >= entries[start][0] - TIME_TOLERANCE:
        required = frozenset(entries[start][1])
        start += 1
    return start, required


class DamageHold:
    """Which steps to hold, and when the hold ends."""

    def __init__(self, schedule, active):
        self.entries = parse_schedule(schedule) if active else []
        self.reset()

    def reset(self):
        """Back to t = 0 (simulator reset): every entry is ahead again."""
        self.next = 0
        self.required = None
        self.since = None
        self.t = None

    @property
    def holding(self):
        return self.required is not None

    def due(self, t, disabled):
        """Call once per step at its time ``t``: True (hold the step) when the entries due by ``t``
        set other legs than ``disabled``."""
        self.next, required = take_due(self.entries, self.next, t)
        if required is None or required == frozenset(disabled):
            return False
        self.required, self.since, self.t = required, time.monotonic(), t
        return True

    def release(self, disabled, logger):
        """End the hold once ``disabled`` is what the schedule set, or (with a warning on
        ``logger``) when ``WAIT_S`` has passed; returns whether the hold has ended."""
        if self.required is None:
            return False
        applied = frozenset(disabled) == self.required
        if not applied and time.monotonic() - self.since < WAIT_S:
            return False
        if not applied:
            logger.warn(f'scheduled damage at t = {self.t:.1f} s ({", ".join(sorted(self.required)) or "none"}) '
                        f'not applied by {DAMAGE_NODE} within {WAIT_S:g} s; going on')
        self.required = None
        return True
