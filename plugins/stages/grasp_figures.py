"""Figures of the grasp stages, rebuilt from records and checkpoints alone."""
from __future__ import annotations

from pathlib import Path

import numpy as np

from plugins.stages.reach_figures import _plt, _save, placement_map

GRASP_COLOURS = {"grasp": "tab:green", "palmar_bump": "tab:purple", "bump": "tab:orange",
                 "miss": "tab:red"}


def aperture_sweep(run_dir: Path, name: str, per: dict) -> str:
    plt = _plt()
    a = sorted(per, key=float)
    x = np.array([float(k) for k in a])
    fig, ax = plt.subplots(figsize=(6, 3.6))
    for key, label, colour in (("observed_bump", "observed bumps", "tab:orange"),
                               ("true_bump", "true bumps", "gold"),
                               ("palmar_bump", "Palmar bumps", "tab:purple")):
        ax.plot(100 * x, [per[k][key] / max(per[k]["trials"], 1) for k in a], "o-", color=colour, label=label)
    ax.set_xlabel("gripper aperture a (% open)")
    ax.set_ylabel("fraction of reaches")
    ax.set_ylim(0, 1.05)
    ax.set_title(f"{name}: the final reaches at each aperture")
    ax.legend(fontsize=8)
    return _save(fig, run_dir, f"{name}_apertures")


def cosine_heatmap(run_dir: Path, name: str, table: dict) -> str:
    plt = _plt()
    pairs = sorted(table)
    values = ["-1.0", "-0.5", "0.0", "0.5", "1.0"]
    rate = np.full((len(pairs), len(values)), np.nan)
    count = np.zeros((len(pairs), len(values)), int)
    for i, p in enumerate(pairs):
        for j, v in enumerate(values):
            cell = table[p].get(v)
            if cell:
                rate[i, j], count[i, j] = cell["rate"], cell["trials"]
    fig, ax = plt.subplots(figsize=(6.4, 6))
    im = ax.imshow(rate, cmap="viridis", vmin=0, vmax=max(np.nanmax(rate) if np.isfinite(rate).any() else 1, 1e-9))
    for i in range(len(pairs)):
        for j in range(len(values)):
            if count[i, j]:
                ax.text(j, i, f"{count[i, j]}", ha="center", va="center", fontsize=6, color="w")
    ax.set_xticks(range(len(values)), values)
    ax.set_yticks(range(len(pairs)), [p.replace("~", " · ") for p in pairs], fontsize=7)
    ax.set_xlabel("rounded cosine similarity")
    ax.set_title(f"{name}: Palmar-bump rate (numbers: trials)")
    fig.colorbar(im, ax=ax, fraction=0.04)
    return _save(fig, run_dir, f"{name}_cosine")


def grasp_outcome(r: dict) -> str:
    return r["observed"].get("outcome", "miss")


def grasp_map(run_dir: Path, name: str, records: list[dict]) -> str:
    return placement_map(run_dir, name, records, outcome=grasp_outcome, colours=GRASP_COLOURS)
