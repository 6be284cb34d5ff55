"""The hormone gland: stimulus H_G, concentration H_C, binding H_R and the MI map (MODEL.md §4).

Paper equations: (1) AHM  H_C(t) = beta*H_C(t-1) + alpha*H_G(t);
(2) iAHM  H_C(t) = beta*H_C(t-1) + alpha*H_G(t) - H_R(t);  (3) H_R(t) = sum_i gamma_i*Receptor_i(t);
(4) MI = 0.17*H_C(t) + 0.02. Readings chosen where the paper is silent are config options.
"""
import math

import numpy as np

from .legs import NUM_LEGS

# A window whose summed squared deviation is below this is flat: its correlation is defined as 0.
FLAT_VARIANCE = 1e-12


def frequency_input(concentration, config):
    """Eq. 4: MI = mi_gain*H_C + mi_offset, clipped to [mi_min, mi_max]."""
    return min(max(config.mi_gain * concentration + config.mi_offset, config.mi_min), config.mi_max)


def abs_pearson(window):
    """|Pearson correlation| of column j with column j + k of ``window`` (shape (n, 2k): x | y), for
    each j < k; 0 where a variance is 0. One centring and one reduction serve both halves."""
    k = window.shape[1] // 2
    d = window - window.mean(axis=0)
    ss = np.einsum('ij,ij->j', d, d).tolist()
    sxy = np.einsum('ij,ij->j', d[:, :k], d[:, k:]).tolist()
    return np.array([0.0 if sxx <= FLAT_VARIANCE or syy <= FLAT_VARIANCE else min(abs(xy) / math.sqrt(sxx * syy), 1.0)
                     for sxx, syy, xy in zip(ss[:k], ss[k:], sxy)])


def concentration_step(previous, stimulus, bound, config, binding_on=True):
    """One step of Eq. 1 / Eq. 2, with H_R = gamma*H_C(t-1)*sum_i R_i (Eq. 3); returns (H_C, H_R).

    clearance (default): H_C = clip01(H - beta*H + alpha*H_G - H_R);
    retention (Eq. 1/2 with beta as written, the decay only: H_R keeps MODEL.md's H_C(t-1) factor):
    H_C = clip01(beta*H + alpha*H_G - H_R). AHM: no H_R term.
    """
    binding = config.gamma * previous * bound if binding_on else 0.0
    kept = previous - config.beta * previous if config.decay_convention == 'clearance' else config.beta * previous
    return min(max(kept + config.alpha * stimulus - binding, 0.0), 1.0), binding


class HormoneGland:
    """The gland of one robot.

    Each :meth:`update` takes the foot contacts measured while the previous commands were applied,
    those commands' CTr pre-motor values (``cpg.ctr_premotor`` of the targets), and the receptors
    that were bound during that step, and returns the new concentration H_C(t). The stimulus pairs
    each leg's contact with the CTr pre-motor command that produced it over the last ``window``
    steps, zero-padded at start (MODEL.md §4). Correlating the target angle instead would give the
    same |r| once the window is full but not before: a padded 0 rad is pre-motor -4, far outside
    the -1..1 range, while pre-motor 0 is mid-range, so the start-up H_C (which sets the first MI
    each receptor holds) would differ.
    """

    def __init__(self, config, mechanism):
        self.config = config
        self.binding_on = mechanism == 'iahm'
        self.reset()

    def reset(self):
        """Back to H_C(0) = 0 with an all-zero window (columns: six foot contact forces, 0 for a
        disabled leg, and six CTr commands). The window keeps forces, not the contact signal, so a
        change of ``contact_signal`` or ``contact_threshold`` (a live parameter of the gland node)
        applies to the whole window at once instead of mixing two signals in one correlation."""
        self._window = np.zeros((self.config.window, 2 * NUM_LEGS))
        self._next = 0
        self.correlations = np.zeros(NUM_LEGS)
        self.concentration = 0.0
        self.stimulus = 0.0
        self.binding = 0.0

    def contact_signal(self, contacts):
        """Raw force, or 0/1 contact above ``contact_threshold`` (option ``contact_signal``)."""
        contacts = np.asarray(contacts, dtype=float)
        if self.config.contact_signal == 'binary':
            return (contacts > self.config.contact_threshold).astype(float)
        return contacts

    def _signal_window(self):
        """The window with its contact columns as the contact signal."""
        if self.config.contact_signal == 'force':
            return self._window
        return np.concatenate([self.contact_signal(self._window[:, :NUM_LEGS]), self._window[:, NUM_LEGS:]], axis=1)

    def update(self, contacts, ctr_commands=None, receptors=None, enabled=None):
        """Advance one control step; returns H_C(t).

        ``ctr_commands`` None (the first step, no command applied yet) records no sample.
        ``receptors`` None means none bound. A disabled leg's contact counts as 0 (MODEL.md §4).
        """
        force = np.asarray(contacts, dtype=float)
        if enabled is not None:
            force = np.where(np.asarray(enabled, dtype=bool), force, 0.0)
        if ctr_commands is not None:
            self._window[self._next, :NUM_LEGS] = force
            self._window[self._next, NUM_LEGS:] = ctr_commands
            self._next = (self._next + 1) % self.config.window
        self.stimulus = self._stimulus()
        bound = 0.0 if receptors is None else float(np.count_nonzero(receptors))
        self.concentration, self.binding = concentration_step(self.concentration, self.stimulus, bound,
                                                              self.config, self.binding_on)
        return self.concentration

    def _stimulus(self):
        """H_G(t): mean (or clipped sum) over legs of |r(contact_i, CTr_i)| over the window."""
        self.correlations = abs_pearson(self._signal_window())
        if self.config.stimulus_reduction == 'sum':
            return float(min(self.correlations.sum(), 1.0))
        return float(self.correlations.mean())
