"""Figures of a search: pairwise objective plots and tuned-against-default validation."""

from __future__ import annotations

from itertools import combinations
from pathlib import Path

import numpy as np

__all__ = ["pairs_figure", "validation_figure"]


def pairs_figure(names, all_values: np.ndarray, front_values: np.ndarray, best, path: Path):
    """Every pair of objectives: all feasible trials, the front, the best compromise."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    pairs = list(combinations(range(len(names)), 2)) or [(0, 0)]
    fig, axes = plt.subplots(1, len(pairs), figsize=(4.2 * len(pairs), 3.6), squeeze=False)
    for ax, (i, j) in zip(axes[0], pairs):
        if i == j:  # one objective: its value by trial
            ax.plot(all_values[:, 0], ".", color="0.6", label="trials")
            ax.set_xlabel("trial")
            ax.set_ylabel(names[0])
            continue
        ax.scatter(all_values[:, i], all_values[:, j], s=8, color="0.7", label="feasible trials")
        order = np.argsort(front_values[:, i])
        ax.plot(front_values[order, i], front_values[order, j], "o-", color="C0", ms=4,
                label="Pareto front")
        if best is not None:
            ax.plot(best[i], best[j], "*", color="C3", ms=14, label="best compromise")
        ax.set_xlabel(names[i])
        ax.set_ylabel(names[j])
    axes[0][0].legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def validation_figure(names, tuned: np.ndarray, default: np.ndarray, path: Path):
    """Per objective, the held-out runs' values with the tuned and with the default gains
    (``tuned``, ``default``: (runs, objectives))."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, len(names), figsize=(3.6 * len(names), 3.4), squeeze=False)
    for k, (ax, name) in enumerate(zip(axes[0], names)):
        ax.boxplot([default[:, k], tuned[:, k]])
        ax.set_xticks([1, 2], ["default", "tuned"])
        ax.set_title(name, fontsize=10)
    fig.suptitle("held-out robust samples")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
