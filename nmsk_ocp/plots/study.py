"""The figure of a batch study (``study.png``): a bar per case of one metric, grouped by a variable."""

from __future__ import annotations

import os
import uuid

from .backend import pyplot


def plot_study(rows: list, variables: list, metric: str, group: str | None, path: str, title: str = "",
               labels: list | None = None, values: list | None = None, unit: str | None = None):
    """A bar per case of ``metric``, cases grouped by the variable ``group``, coloured by the next variable.

    ``labels`` (one mapping variable -> label per row, default: the row's
    values as text) names the groups, colours and ticks. Failed cases are
    marked with a red cross, cases not run yet are left empty. Returns
    ``path``, or None when no done case has the metric.

    Example
    -------
    >>> plot_study(rows, ["subject", "trial"], "rmse_training_norm", "subject",
    ...            "study.png")                                           # doctest: +SKIP
    'study.png'
    """
    # the caller reads the figures and labels (the study knows its rows' form; this module draws)
    values = [r.get(metric) if r["outcome"] == "done" else None for r in rows] if values is None else values
    if not any(v is not None for v in values):
        return None
    plt = pyplot()
    others = [v for v in variables if v != group]
    colour_by = others[0] if others else None

    labels = labels or [{} for _ in rows]

    def lab(i, name):
        return labels[i][name] if name in labels[i] else (str(rows[i][name]) if name in rows[i] else "-")

    idx = range(len(rows))
    groups = list(dict.fromkeys(lab(i, group) for i in idx)) if group else [""]
    colours = list(dict.fromkeys(lab(i, colour_by) for i in idx)) if colour_by else []
    cmap = plt.get_cmap("tab10")
    fig, ax = plt.subplots(figsize=(max(6.0, 0.32 * len(rows) + 2.0), 4.2))
    x, ticks, ticklabels = 0.0, [], []
    for g in groups:
        members = [i for i in idx if not group or lab(i, group) == g]
        start = x
        for i in members:
            r, v = rows[i], values[i]
            c = cmap(colours.index(lab(i, colour_by)) % 10) if colour_by else cmap(0)
            if v is not None:
                ax.bar(x, v, color=c, width=0.8)
            elif r["outcome"] == "failed":
                ax.plot([x], [0.0], marker="x", color="red", markersize=9, mew=2)
            ticks.append(x)
            ticklabels.append("_".join(lab(i, o) for o in others) if others else r["case"])
            x += 1.0
        if group:
            ax.text((start + x - 1.0) / 2, 1.01, g, transform=ax.get_xaxis_transform(), ha="center", va="bottom",
                    fontsize=9)
            ax.axvline(x, color="0.8", lw=0.8, ls=":")
        x += 1.0
    ax.set_xticks(ticks)
    ax.set_xticklabels(ticklabels, rotation=60 if len(rows) > 8 else 0, ha="right" if len(rows) > 8 else "center",
                       fontsize=8)
    ax.set_ylabel(f"{metric} [{unit}]" if unit else metric)
    if colour_by and len(colours) <= 12:
        from matplotlib.patches import Patch
        handles = [Patch(color=cmap(i % 10), label=c) for i, c in enumerate(colours)]
        if any(r["outcome"] == "failed" for r in rows):
            handles.append(plt.Line2D([], [], marker="x", color="red", ls="", label="failed"))
        ax.legend(handles=handles, title=colour_by, fontsize=8, title_fontsize=8, loc="upper left",
                  bbox_to_anchor=(1.0, 1.0))
    ax.set_title(title + (f" (grouped by {group})" if group else ""), pad=18 if group else 6, fontsize=10)
    ax.set_xlim(-1.0, x - 1.0)
    fig.tight_layout()
    tmp = f"{path}.{uuid.uuid4().hex[:8]}.png"
    fig.savefig(tmp, dpi=110)
    plt.close(fig)
    os.replace(tmp, path)
    return path
