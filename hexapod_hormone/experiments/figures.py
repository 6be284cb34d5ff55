"""The report's figures (PNG), drawn from the run CSVs (cf. paper Figs. 5-8)."""
from pathlib import Path

import matplotlib

matplotlib.use('Agg')
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from ..core.legs import LEGS  # noqa: E402
from .metrics import PAPER, STANCE_THRESHOLD_N, Trajectory  # noqa: E402
from .report import scenario_order  # noqa: E402
from .runner import read_csv  # noqa: E402
from .scenarios import MECHANISMS  # noqa: E402

COLORS = {'ahm': 'tab:red', 'iahm': 'tab:blue', 'tripod': 'tab:gray'}
GAIT_WINDOW_S = 30.0
DPI = 90


def _trajectory(doc):
    _, data = read_csv(doc['_csv'])
    return Trajectory(data, doc['config']['control_period'], damage_at=doc['damage_at'])


def _groups(runs):
    """``{scenario: {mechanism: [docs sorted by seed]}}`` of the paper scenarios (sweeps excluded)."""
    groups = {}
    for doc in runs:
        if not doc['scenario'].startswith('sweep/'):
            groups.setdefault(doc['scenario'], {}).setdefault(doc['mechanism'], []).append(doc)
    return {s: {k: sorted(v, key=lambda d: d['seed']) for k, v in sorted(g.items(), key=lambda kv: _order(kv[0]))}
            for s, g in sorted(groups.items(), key=lambda kv: scenario_order(kv[0]))}


def _order(mechanism):
    return MECHANISMS.index(mechanism) if mechanism in MECHANISMS else len(MECHANISMS)


def _save(fig, path):
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=DPI)
    plt.close(fig)
    return path


def bars(summary, path):
    """Distance along X and CoM height, mean +- SD per scenario x mechanism, paper's values hatched (Fig. 5)."""
    scenarios = [s for s in summary if not s.startswith('sweep/')]
    fig, axes = plt.subplots(1, 2, figsize=(10, 3.8))
    for ax, metric, ylabel in ((axes[0], 'distance_x', 'distance along X (m)'),
                               (axes[1], 'com_height_mean', 'trunk-centre height (cm)')):
        width = 0.8 / (len(MECHANISMS) + 2)
        for i, scenario in enumerate(scenarios):
            k = 0
            for mechanism in MECHANISMS:
                group = summary[scenario].get(mechanism)
                if group is None or metric not in group['metrics'] or group['metrics'][metric]['mean'] is None:
                    continue
                stat = group['metrics'][metric]
                ax.bar(i + k * width, stat['mean'], width, yerr=stat['sd'], color=COLORS[mechanism], capsize=3,
                       label=mechanism if i == 0 else None)
                k += 1
                paper = PAPER.get((scenario, mechanism, metric))
                if paper:
                    ax.bar(i + k * width, paper[0], width, yerr=paper[1], color='white', edgecolor=COLORS[mechanism],
                           hatch='//', capsize=3, label=f'paper {mechanism}' if i == 0 else None)
                    k += 1
        ax.set_xticks(np.arange(len(scenarios)) + 0.3)
        ax.set_xticklabels(scenarios)
        ax.set_ylabel(ylabel)
    axes[0].legend(fontsize=7)
    fig.tight_layout()
    return _save(fig, path)


def _window(traj):
    end = traj.t[-1]
    if traj.damage_at is not None:
        start = min(traj.damage_at + GAIT_WINDOW_S, max(end - GAIT_WINDOW_S, traj.damage_at))
    else:
        start = end - GAIT_WINDOW_S
    return max(start, traj.t[0]), min(start + GAIT_WINDOW_S, end)


def gait(scenario, docs_by_mechanism, path):
    """Gait diagram (stance = contact > STANCE_THRESHOLD_N) over a window, and per-leg MI traces (Fig. 6)."""
    mechs = list(docs_by_mechanism)
    fig, axes = plt.subplots(2, len(mechs), figsize=(4.2 * len(mechs), 5.5), squeeze=False)
    for j, mechanism in enumerate(mechs):
        doc = docs_by_mechanism[mechanism][0]
        traj = _trajectory(doc)
        t0, t1 = _window(traj)
        sel = (traj.t >= t0) & (traj.t <= t1)
        t = traj.t[sel]
        stance = traj.legs('contact')[sel] > STANCE_THRESHOLD_N
        ax = axes[0, j]
        for i, leg in enumerate(LEGS):
            row = len(LEGS) - 1 - i
            edges = np.flatnonzero(np.diff(np.concatenate([[0], stance[:, i].astype(int), [0]])))
            spans = [(t[a], (t[b - 1] if b - 1 < len(t) else t[-1]) - t[a] + traj.control_period)
                     for a, b in zip(edges[::2], edges[1::2])]
            ax.broken_barh(spans, (row - 0.4, 0.8), color='black')
        ax.set_yticks(range(len(LEGS)))
        ax.set_yticklabels(LEGS[::-1])
        ax.set_xlim(t0, t1)
        ax.set_title(f'{mechanism} seed {doc["seed"]}: stance (black)', fontsize=9)
        ax.set_xlabel('t (s)')
        ax = axes[1, j]
        mi = traj.legs('MI')
        for i, leg in enumerate(LEGS):
            ax.plot(traj.t, mi[:, i], lw=0.8, label=leg)
        ax.axvspan(t0, t1, color='yellow', alpha=0.2)
        if traj.damage_at is not None:
            ax.axvline(traj.damage_at, color='k', ls='--', lw=0.8)
        ax.set_ylim(0.0, 0.2)
        ax.set_xlabel('t (s)')
        ax.set_ylabel('MI')
        ax.legend(fontsize=6, ncol=3)
    fig.suptitle(scenario)
    fig.tight_layout()
    return _save(fig, path)


def paths_and_heading(scenario, docs_by_mechanism, path):
    """XY paths of every seed and heading vs time, damage instant marked (Fig. 7)."""
    fig, (ax_xy, ax_h) = plt.subplots(1, 2, figsize=(11, 4))
    for mechanism, docs in docs_by_mechanism.items():
        for n, doc in enumerate(docs):
            traj = _trajectory(doc)
            label = mechanism if n == 0 else None
            x, y = traj.col('x'), traj.col('y')
            ax_xy.plot(x, y, color=COLORS.get(mechanism), lw=0.8, label=label)
            ax_h.plot(traj.t, np.degrees(np.unwrap(traj.col('yaw'))), color=COLORS.get(mechanism), lw=0.8,
                      label=label)
            if traj.damage_at is not None:
                k = traj.damage_index()
                ax_xy.plot(x[k], y[k], 'o', ms=4, mfc='none', color=COLORS.get(mechanism))
    any_doc = next(iter(docs_by_mechanism.values()))[0]
    if any_doc['damage_at'] is not None:
        ax_h.axvline(any_doc['damage_at'], color='k', ls='--', lw=0.8, label='damage')
    ax_xy.set_aspect('equal', adjustable='datalim')
    ax_xy.set_xlabel('x (m)')
    ax_xy.set_ylabel('y (m)')
    ax_xy.set_title(f'{scenario}: paths (o = damage)' if any_doc['damage_at'] is not None else f'{scenario}: paths')
    ax_h.set_xlabel('t (s)')
    ax_h.set_ylabel('heading (deg, unwrapped)')
    for ax in (ax_xy, ax_h):
        ax.legend(fontsize=7)
    fig.tight_layout()
    return _save(fig, path)


def hormone(scenario, docs_by_mechanism, path):
    """H_C and H_G over time for the hormone mechanisms (first seed), damage instant marked (Fig. 8)."""
    mechs = [k for k in docs_by_mechanism if k != 'tripod']
    if not mechs:
        return None
    fig, axes = plt.subplots(len(mechs), 1, figsize=(9, 2.6 * len(mechs)), squeeze=False, sharex=True)
    for ax, mechanism in zip(axes[:, 0], mechs):
        doc = docs_by_mechanism[mechanism][0]
        traj = _trajectory(doc)
        ax.plot(traj.t, traj.col('H_G'), lw=0.6, color='tab:orange', label='H_G (stimulus)')
        ax.plot(traj.t, traj.col('H_C'), lw=1.0, color=COLORS[mechanism], label='H_C (concentration)')
        if traj.damage_at is not None:
            ax.axvline(traj.damage_at, color='k', ls='--', lw=0.8, label='damage')
        ax.set_ylim(0, 1)
        ax.set_ylabel(f'{mechanism} seed {doc["seed"]}')
        ax.legend(fontsize=7, loc='upper right')
    axes[-1, 0].set_xlabel('t (s)')
    fig.suptitle(f'{scenario}: hormone')
    fig.tight_layout()
    return _save(fig, path)


def sweep_bars(summary, path, metric='distance_x', ylabel='distance along X (m)'):
    """One bar per sweep point x mechanism (mean +- SD), the sweep's effect on one metric."""
    points = [s for s in summary if s.startswith('sweep/')]
    if not points:
        return None
    fig, ax = plt.subplots(figsize=(max(6, 1.8 * len(points)), 4))
    width = 0.8 / len(MECHANISMS)
    for i, point in enumerate(points):
        for k, mechanism in enumerate(MECHANISMS):
            group = summary[point].get(mechanism)
            if group and group['metrics'].get(metric, {}).get('mean') is not None:
                stat = group['metrics'][metric]
                ax.bar(i + k * width, stat['mean'], width, yerr=stat['sd'], color=COLORS[mechanism], capsize=3,
                       label=mechanism if i == 0 else None)
    ax.set_xticks(np.arange(len(points)) + 0.4)
    labels = []
    for p in points:                      # sweep/<scenario>/<k=v+k=v>: one line each, keys without section
        scenario, _, point = p[len('sweep/'):].partition('/')
        labels.append('\n'.join([scenario] + [kv.split('.', 1)[-1] for kv in point.split('+')]))
    ax.set_xticklabels(labels, fontsize=7)
    ax.set_ylabel(ylabel)
    ax.legend(fontsize=7)
    fig.tight_layout()
    return _save(fig, path)


def make_figures(out, runs, summary):
    """Every figure for the runs under ``out`` into ``out/figures``; returns their paths."""
    folder = Path(out) / 'figures'
    made = []
    groups = _groups(runs)
    if groups:
        made.append(bars(summary, folder / 'bars.png'))
    for scenario, by_mech in groups.items():
        made.append(gait(scenario, by_mech, folder / f'gait_{scenario}.png'))
        made.append(paths_and_heading(scenario, by_mech, folder / f'paths_{scenario}.png'))
        made.append(hormone(scenario, by_mech, folder / f'hormone_{scenario}.png'))
    made.append(sweep_bars(summary, folder / 'sweep_distance.png'))
    return [p for p in made if p is not None]
