"""``python -m hexapod_hormone.experiments.summary RECORD.csv OUT.png``: a one-page summary of a
run record (XY path, heading, H_C and H_G over time, damage instants marked)."""
import sys

import numpy as np

from ..core.record import COLUMNS
from .runner import read_csv


def load_record(path):
    """A record CSV as ``{column: array}``; its header must be exactly :data:`COLUMNS`."""
    _, data = read_csv(path)
    return {name: data[:, i] for i, name in enumerate(COLUMNS)}


def damage_times(record):
    """Times at which the set of enabled legs changes."""
    enabled = np.stack([record[c] for c in COLUMNS if c.startswith('enabled_')], axis=1)
    changes = np.any(np.diff(enabled, axis=0) != 0, axis=1)
    return record['t'][1:][changes]


def plot_summary(record, path):
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    t = record['t']
    fig, axes = plt.subplots(1, 3, figsize=(13, 3.8))
    axes[0].plot(record['x'], record['y'])
    axes[0].plot(record['x'][:1], record['y'][:1], 'go', label='start')
    axes[0].set(xlabel='x (m)', ylabel='y (m)', title='path', aspect='equal')
    axes[1].plot(t, np.degrees(np.unwrap(record['yaw'])))
    axes[1].set(xlabel='t (s)', ylabel='heading (deg)', title='heading')
    axes[2].plot(t, record['H_C'], label='H_C')
    axes[2].plot(t, record['H_G'], label='H_G', alpha=0.7)
    axes[2].set(xlabel='t (s)', title='hormone', ylim=(0, 1))
    axes[2].legend()
    for ax in axes[1:]:
        for td in damage_times(record):
            ax.axvline(td, color='r', ls='--', lw=1)
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)


def main(argv=None):
    argv = sys.argv[1:] if argv is None else argv
    if len(argv) != 2:
        print(__doc__, file=sys.stderr)
        return 2
    try:
        record = load_record(argv[0])
    except (OSError, ValueError) as exc:
        print(f'error: {exc}', file=sys.stderr)
        return 2
    if len(record['t']) < 2:
        print(f'error: {argv[0]} has fewer than two steps', file=sys.stderr)
        return 2
    try:
        plot_summary(record, argv[1])
    except OSError as exc:
        print(f'error: cannot write {argv[1]}: {exc.strerror or exc}', file=sys.stderr)
        return 2
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
