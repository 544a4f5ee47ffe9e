"""Draw the method page's diagrams: ``docs/img/method_context.png`` and ``method_stages.png``.

The PNGs are committed; run this after changing it (about 2 s)::

    python docs/_scripts/make_method_figures.py
"""

from __future__ import annotations

from pathlib import Path

from matplotlib.figure import Figure
from matplotlib.patches import FancyArrowPatch, FancyBboxPatch

IMG = Path(__file__).resolve().parents[1] / "img"
BLUE, ORANGE, GREEN, GREY, RED = "#4c72b0", "#dd8452", "#55a868", "#b0b0b0", "#c44e52"


def box(ax, x, y, w, h, text, color, *, fontsize=9, alpha=0.25, dashed=False):
    ax.add_patch(
        FancyBboxPatch(
            (x, y),
            w,
            h,
            boxstyle="round,pad=0.02,rounding_size=0.08",
            facecolor=color,
            edgecolor=color,
            alpha=alpha,
            linestyle="--" if dashed else "-",
        )
    )
    ax.add_patch(
        FancyBboxPatch(
            (x, y),
            w,
            h,
            boxstyle="round,pad=0.02,rounding_size=0.08",
            fill=False,
            edgecolor=color,
            linestyle="--" if dashed else "-",
        )
    )
    ax.text(x + w / 2, y + h / 2, text, ha="center", va="center", fontsize=fontsize)


def arrow(ax, start, end, color="k", style="-|>", **kw):
    ax.add_patch(
        FancyArrowPatch(start, end, arrowstyle=style, mutation_scale=12, color=color, lw=1.2, **kw)
    )


def context_figure(path):
    """One 6-s trial: its 1-s windows, the K = 4 histories and the next-window targets."""
    fig = Figure(figsize=(9, 3.9), layout="constrained")
    ax = fig.subplots()
    n_windows, k = 6, 4
    # The trial as windows.
    for j in range(n_windows):
        box(ax, j, 4.2, 0.9, 0.6, f"$x_{{{j + 1}}}$", BLUE, fontsize=10)
    ax.text(-0.15, 4.5, "trial\n(1-s windows)", ha="right", va="center", fontsize=9)
    # Contexts for t = 1, 3, 5 (padding shown hatched).
    rows = [(1, 3.1), (3, 2.1), (5, 1.1)]
    for t, y in rows:
        for i in range(k):
            src = t - k + 1 + i  # window index (1-based) in the history
            pad = src < 1
            x = t - k + i
            label = "$x_1$" if pad else f"$x_{{{src}}}$"
            box(ax, x, y, 0.9, 0.6, label, GREY if pad else BLUE, fontsize=9, dashed=pad)
        box(ax, t, y, 0.9, 0.6, f"$x_{{{t + 1}}}$", ORANGE, fontsize=9)
        arrow(ax, (t - 0.08, y + 0.3), (t + 0.02, y + 0.3))
        ax.text(
            n_windows + 0.2,
            y + 0.3,
            f"$t={t}$: history $X_{{{t}}}$ $\\to$ target $x_{{{t + 1}}}$",
            va="center",
            fontsize=9,
        )
    ax.text(
        -2.9,
        0.35,
        "dashed: left padding with the trial's first window.  orange: the next window, "
        "Stage 1's target (EMA encoder).\nThe last window has no next window: it is never "
        "a Stage 1 target, but it is decided in Stage 2.  Histories never cross a trial.",
        fontsize=8,
        va="center",
    )
    ax.set_xlim(-3, n_windows + 3.6)
    ax.set_ylim(0, 5)
    ax.set_axis_off()
    ax.set_title("Contexts: K = 4 consecutive 1-s windows, inside one trial", fontsize=11)
    fig.savefig(path, dpi=110)


def stages_figure(path):
    """Stage 1 (latent prediction + weak intent classification) and Stage 2 (decoding)."""
    fig = Figure(figsize=(11, 4.6), layout="constrained")
    ax1, ax2 = fig.subplots(1, 2, width_ratios=[1.25, 1])
    for ax in (ax1, ax2):
        ax.set_xlim(0, 10)
        ax.set_ylim(0, 7)
        ax.set_axis_off()

    ax = ax1
    ax.set_title("Stage 1: task-guided latent prediction (TLPPretrainer)", fontsize=11)
    box(ax, 0.1, 5.6, 2.6, 0.8, "$x_{t-3} \\ldots x_t$", BLUE)
    box(ax, 0.1, 3.8, 2.6, 1.0, "encoder $E_\\theta$\n(shared weights)", BLUE)
    arrow(ax, (1.4, 5.6), (1.4, 4.85))
    box(ax, 0.1, 1.6, 2.6, 1.4, "history latents\n$S_{t-3} \\ldots S_t$", BLUE, alpha=0.12)
    arrow(ax, (1.4, 3.8), (1.4, 3.05))
    box(ax, 3.3, 3.6, 2.6, 1.2, "intent branch $G_\\psi$\n(Transformer +\nsummary token)", GREEN)
    arrow(ax, (2.75, 2.5), (3.3, 4.0))
    box(ax, 3.3, 0.5, 2.6, 1.4, "predictor $W_\\phi$\n(RoPE attention)", GREEN)
    arrow(ax, (2.75, 2.1), (3.3, 1.3))
    arrow(ax, (4.6, 3.6), (4.6, 1.95))
    ax.text(4.7, 2.75, "$c_t$", fontsize=10)
    box(ax, 6.6, 4.1, 2.5, 0.9, "$\\lambda_{cls}\\,$CE$(o_{aux}, h_t)$", RED, fontsize=9)
    arrow(ax, (5.95, 4.3), (6.6, 4.5))
    ax.text(6.0, 4.75, "$o_{aux}$", fontsize=9)
    box(ax, 6.6, 5.6, 3.2, 0.8, "$x_{t+1}$ → EMA encoder $\\bar E$", ORANGE)
    box(
        ax,
        6.6,
        1.9,
        3.2,
        1.5,
        "$\\|\\hat S_{t+1} - \\mathrm{sg}(S_{t+1})\\|^2$\n$+\\,0.1\\,(1 - \\cos)$",
        RED,
        fontsize=9,
    )
    arrow(ax, (9.45, 5.6), (9.45, 3.45))
    ax.text(8.6, 4.0, "$S_{t+1}$", fontsize=9)
    arrow(ax, (5.95, 1.3), (6.6, 2.3))
    ax.text(6.0, 1.75, "$\\hat S_{t+1}$", fontsize=9)
    ax.text(
        0.1,
        0.05,
        "$\\bar\\theta \\leftarrow 0.995\\,\\bar\\theta + 0.005\\,\\theta$ "
        "(no gradient through the target)",
        fontsize=8,
    )

    ax = ax2
    ax.set_title("Stage 2: decoding (EEGVIDClassifier)", fontsize=11)
    box(ax, 0.2, 5.6, 3.6, 0.8, "$x_{t-3} \\ldots x_t$ (history only)", BLUE)
    box(
        ax,
        0.2,
        3.4,
        3.6,
        1.6,
        "pretrained stack\n$E_\\theta$, $G_\\psi$, $W_\\phi$\n(fine-tuned)",
        GREEN,
    )
    arrow(ax, (2.0, 5.6), (2.0, 5.05))
    box(ax, 0.2, 1.5, 3.6, 1.2, "decoder input\n$u_t = [S_t, c_t, w_t]$", BLUE, alpha=0.12)
    arrow(ax, (2.0, 3.4), (2.0, 2.75))
    box(ax, 4.6, 1.5, 2.2, 1.2, "classifier\n$C_\\omega$ → logits", GREEN)
    arrow(ax, (3.85, 2.1), (4.6, 2.1))
    box(
        ax,
        4.6,
        3.5,
        5.2,
        1.9,
        "CE $+\\ 0.1\\,L_{coord}$ $+\\ 0.03\\,L_{keep}$\n\n"
        "$L_{coord}$: expected row and column\nof softmax(logits) vs the true cell\n"
        "$L_{keep}$: Stage 1's prediction, kept",
        RED,
        fontsize=8.5,
    )
    arrow(ax, (5.7, 2.75), (5.7, 3.5))
    box(ax, 7.3, 1.5, 2.5, 1.2, "window decision\n→ trial decision", ORANGE, fontsize=9)
    arrow(ax, (6.85, 2.1), (7.3, 2.1))
    ax.text(
        0.2,
        0.4,
        "Any braindecode backbone (the TLP- variants): the pretrained backbone goes back\n"
        "under its original head, fine-tuned exactly like the plain backbone.",
        fontsize=8,
    )
    fig.savefig(path, dpi=110)


if __name__ == "__main__":
    IMG.mkdir(exist_ok=True)
    context_figure(IMG / "method_context.png")
    stages_figure(IMG / "method_stages.png")
    print("wrote", IMG / "method_context.png", "and", IMG / "method_stages.png")
