"""The paper's figures from fresh simulations, on fara_drake.output.plotting's Figures.

Each function returns a Figure (fara_drake.output.plotting.save writes it); colours are fixed
per method so every figure reads the same way. Every per-joint panel and bar group is
drawn for as many joints as the runs have."""

from __future__ import annotations

import numpy as np

from ..output.plotting import COLORS, styled, subplots
from ..paper.fixed_time import REMARK3

PAPER_LABELS = ("A1", "A2", "A3", "A4", "A5")
SYSTEM_COLORS = {"L1": "#1f77b4", "L2": "#2ca02c", "T1": "#d62728"}
FIG1_R0 = (0.2, 0.5, 1.0, 2.0, 5.0, 20.0, 100.0)


def num_joints(results) -> int:
    return next(iter(results.values())).trajectory.q.shape[1]


def figure1_data(r0s=FIG1_R0):
    """{kind: {"bound": T, "runs": {r0: SettlingRun}}} for Remark 3's L1, L2, T1."""
    return {
        kind: {
            "bound": system.bound(),
            "runs": {r0: system.simulate(r0, t_end=system.bound() * 1.1) for r0 in r0s},
        }
        for kind, system in REMARK3.items()
    }


@styled
def figure1(data):
    """Figure 1: r(t) of L1, L2, T1 from several initial conditions, with their bounds,
    and the settling time against the initial condition."""
    fig, (a, b, c) = subplots(1, 3, figsize=(15, 4.6))
    for kind, entry in data.items():
        color = SYSTEM_COLORS[kind]
        for i, (r0, run) in enumerate(entry["runs"].items()):
            label = kind if i == 0 else None
            if r0 <= 5:
                a.plot(run.t, run.r, color=color, lw=1.2, label=label)
            b.semilogy(run.t, np.maximum(np.abs(run.r), 1e-10), color=color, lw=1.2, label=label)
        for ax in (a, b):
            ax.axvline(entry["bound"], color=color, ls="--", lw=1)
        r0s = list(entry["runs"])
        c.semilogx(
            r0s,
            [entry["runs"][r].settling_time for r in r0s],
            "o-",
            color=color,
            label=f"{kind} measured",
        )
        c.axhline(
            entry["bound"],
            color=color,
            ls="--",
            lw=1,
            label=f"{kind} bound {entry['bound']:.3f} s",
        )
    _label_figure1(fig, a, b, c)
    return fig


def _label_figure1(fig, a, b, c) -> None:
    a.set(title="(a) r(t), r(0) <= 5 (dashed: bounds)", xlabel="t (s)", ylabel="r")
    b.set(title="(b) |r(t)|, r(0) up to 100", xlabel="t (s)", ylabel="|r|", ylim=(1e-9, 200))
    c.set(
        title="(c) settling time (|r| <= 1e-8) vs r(0)", xlabel="r(0)", ylabel="settling time (s)"
    )
    a.legend()
    b.legend()
    c.legend(ncol=2)
    fig.suptitle(
        "Figure 1: fixed-time systems of Lemma 1 (L1), Lemma 2 (L2) and Theorem 1 (T1), "
        "Remark 3 parameters"
    )


@styled
def tracking(results, case, figure_number):
    """Figures 4/10: q_d and q per joint, all methods."""
    n = num_joints(results)
    fig, axes = subplots(n, 1, figsize=(10, 8 * n / 3), sharex=True, squeeze=False)
    axes = axes[:, 0]
    first = next(iter(results.values())).trajectory
    for i, ax in enumerate(axes):
        ax.plot(first.t, first.q_d[:, i], "k--", lw=2, label="reference")
        for label, r in results.items():
            ax.plot(r.trajectory.t, r.trajectory.q[:, i], color=COLORS[label], lw=1, label=label)
        ax.set_ylabel(f"joint {i + 1} (rad)")
        inset = ax.inset_axes([0.62, 0.1, 0.35, 0.5])
        for label, r in results.items():
            keep = r.trajectory.t <= 1.0
            inset.plot(r.trajectory.t[keep], r.trajectory.q[keep, i], color=COLORS[label], lw=1)
        keep = first.t <= 1.0
        inset.plot(first.t[keep], first.q_d[keep, i], "k--", lw=1.5)
        inset.set_title("0-1 s", fontsize=8)
        inset.tick_params(labelsize=7)
    axes[0].legend(ncol=6, loc="upper left")
    axes[-1].set_xlabel("t (s)")
    fig.suptitle(f"Figure {figure_number}: tracking, {case} reference")
    return fig


@styled
def tracking_error(results, case, joint, figure_number):
    """Figures 5-7/11-13: e = q_d - q of one joint, all methods: linear with a 0-1 s inset,
    and |e| on a log scale over the RMSE window."""
    fig, (lin, log) = subplots(1, 2, figsize=(13, 4.6))
    inset = lin.inset_axes([0.45, 0.35, 0.5, 0.55])
    for label, r in results.items():
        tr = r.trajectory
        e = tr.e[:, joint]
        lin.plot(tr.t, e, color=COLORS[label], lw=1, label=label)
        keep = tr.t <= 1.0
        inset.plot(tr.t[keep], e[keep], color=COLORS[label], lw=1)
        late = tr.t >= 1.5
        log.semilogy(
            tr.t[late],
            np.maximum(np.abs(e[late]), 1e-13),
            color=COLORS[label],
            lw=0.6,
            label=label,
        )
    inset.set_title("0-1 s", fontsize=8)
    inset.tick_params(labelsize=7)
    lin.set(xlabel="t (s)", ylabel=f"e{joint + 1} (rad)", title="tracking error")
    log.set(
        xlabel="t (s)",
        ylabel=f"|e{joint + 1}| (rad)",
        title="steady state, log scale (t >= 1.5 s)",
    )
    lin.legend(loc="lower right")
    fig.suptitle(f"Figure {figure_number}: joint {joint + 1} tracking error, {case} reference")
    return fig


@styled
def rmse_iae_bars(results, case, paper_rmse, paper_iae, figure_number):
    """Figures 8/14: RMSE and IAE per joint and method (log scale), paper values as marks."""
    fig, axes = subplots(1, 2, figsize=(13, 4.6))
    n = num_joints(results)
    labels = list(results)
    width = 0.8 / len(labels)
    end = next(iter(results.values())).trajectory.t[-1]
    for ax, key, paper, title in (
        (axes[0], "rmse", paper_rmse, f"(a) RMSE, 1.5-{end:g} s (rad)"),
        (axes[1], "iae", paper_iae, "(b) IAE (rad s)"),
    ):
        for k, label in enumerate(labels):
            x = np.arange(n) + (k - (len(labels) - 1) / 2) * width
            ax.bar(
                x, getattr(results[label].metrics, key), width, color=COLORS[label], label=label
            )
            if len(paper.get(label, ())) == n:
                ax.plot(
                    x,
                    paper[label],
                    "k_",
                    ms=12,
                    mew=2,
                    label="paper (Tables 2-5)" if k == 0 else None,
                )
        ax.set_yscale("log")
        ax.set_xticks(range(n), [f"joint {i + 1}" for i in range(n)])
        ax.set_title(title)
    axes[0].legend(ncol=2)
    fig.suptitle(f"Figure {figure_number}: RMSE and IAE, {case} reference (black marks: paper)")
    return fig


@styled
def torques(results, case, figure_number, zoom=None):
    """Figures 9/15: control torque per joint, all methods, with a zoom that shows chattering
    (50 ms from a third of the run: 5-5.05 s on the paper's 15 s)."""
    end = next(iter(results.values())).trajectory.t[-1]
    zoom = zoom or (round(end / 3, 3), round(end / 3, 3) + 0.05)
    n = num_joints(results)
    fig, axes = subplots(n, 1, figsize=(10, 8.5 * n / 3), sharex=True, squeeze=False)
    axes = axes[:, 0]
    for i, ax in enumerate(axes):
        inset = ax.inset_axes([0.55, 0.5, 0.42, 0.45])
        for label, r in results.items():
            tr = r.trajectory
            ax.plot(tr.t, tr.tau[:, i], color=COLORS[label], lw=0.7, label=label)
            keep = (tr.t >= zoom[0]) & (tr.t <= zoom[1])
            inset.step(tr.t[keep], tr.tau[keep, i], where="post", color=COLORS[label], lw=0.9)
        peak = max(
            np.abs(r.trajectory.tau[r.trajectory.t >= 0.1, i]).max() for r in results.values()
        )
        ax.set_ylim(-1.2 * peak, 1.2 * peak)  # the start-up spike is in the report, not here
        ax.set_ylabel(f"tau{i + 1} (N m)")
        inset.set_title(f"zoom {zoom[0]:g}-{zoom[1]:g} s (samples held 1 ms)", fontsize=8)
        inset.tick_params(labelsize=7)
    axes[0].legend(ncol=6, loc="lower left")
    axes[-1].set_xlabel("t (s)")
    fig.suptitle(
        f"Figure {figure_number}: control torques, {case} reference "
        "(y range from t >= 0.1 s; start-up peaks in the report)"
    )
    return fig
