"""Paper-style figures: time courses (Figs. 6-13) and the combined coupling matrix (Fig. 3)."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from nad.services.organization.network import Network  # noqa: E402

# Fig. 3 palette; the negative entries are the displayed -gamma.
PALETTE = {
    -0.5: "black",
    -0.3: "green",
    0.15: "cyan",
    0.2: "pink",
    0.25: "red",
    0.5: "yellow",
    0.75: "blue",
}
OTHER = "grey"


def time_course(values: np.ndarray, title: str, out: Path) -> Path:
    """Neurons on the vertical axis, steps on the horizontal one; positive = excited."""
    fig, ax = plt.subplots(figsize=(10, 7))
    image = ax.imshow(
        np.clip(values.T, -0.6, 0.6),
        aspect="auto",
        origin="lower",
        cmap="coolwarm",
        vmin=-0.6,
        vmax=0.6,
        interpolation="nearest",
    )
    ax.set_xlabel("time step")
    ax.set_ylabel("neuron number")
    ax.set_title(title)
    fig.colorbar(image, ax=ax, label="activity (clipped to +-0.6)")
    fig.tight_layout()
    fig.savefig(out, dpi=90)
    plt.close(fig)
    return out


def run_figures(
    u: np.ndarray, m: np.ndarray, task: str, out_dir: str | Path, prefix: str | None = None
) -> list[Path]:
    """The two time courses, titled after ``task`` ('1A'), files ``<prefix>_motivation.png`` and
    ``<prefix>_activation.png`` (prefix default ``task<task>``, the paper's tasks)."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    prefix = f"task{task}" if prefix is None else prefix
    return [
        time_course(
            m, f"Motivational neural excitation in task {task}", out / f"{prefix}_motivation.png"
        ),
        time_course(
            u, f"Behavioral neural excitation in task {task}", out / f"{prefix}_activation.png"
        ),
    ]


def coupling_image(net: Network) -> np.ndarray:
    """RGB image of A + H - gamma (diagonal = self-excitation), one pixel per entry."""
    combined = (net.A + net.H - net.gamma).toarray()
    rgb = np.ones((net.n, net.n, 3))
    rows, cols = np.nonzero(combined)
    for i, j in zip(rows, cols, strict=True):
        value = round(float(combined[i, j]), 3)
        rgb[i, j] = matplotlib.colors.to_rgb(PALETTE.get(value, OTHER))
    return rgb


def matrix_figure(net: Network, out: str | Path) -> Path:
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig, ax = plt.subplots(figsize=(9, 9))
    ax.imshow(coupling_image(net), interpolation="nearest")
    ax.set_xlabel("source neuron j")
    ax.set_ylabel("receiving neuron i")
    ax.set_title(f"{net.name}: combined coupling matrix (A + H - gamma)")
    handles = [matplotlib.patches.Patch(color=c, label=f"{v:+g}") for v, c in PALETTE.items()]
    handles.append(matplotlib.patches.Patch(color=OTHER, label="other"))
    ax.legend(handles=handles, loc="upper right", fontsize=8)
    fig.tight_layout()
    fig.savefig(out, dpi=90)
    plt.close(fig)
    return out
