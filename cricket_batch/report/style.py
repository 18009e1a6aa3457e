"""The look of every figure: matplotlib headless (Agg), a paper column's size and type,
the gaits' colours and labels, and saving as PNG + PDF."""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from ..control.registry import REGISTRY  # noqa: E402
from ..io import safe_name  # noqa: E402

COL_W_IN = 3.5


class _ByGait(Mapping):
    """gait name -> one field of its registry entry, read afresh at each use."""

    def __init__(self, field: str):
        self.field = field

    def __getitem__(self, name: str):
        return getattr(REGISTRY[name], self.field)

    def __iter__(self):
        return iter(list(REGISTRY))

    def __len__(self) -> int:
        return len(REGISTRY)


GAIT_LABEL: Mapping[str, str] = _ByGait("label")
GAIT_COLOR: Mapping[str, str] = _ByGait("color")

plt.rcParams.update(
    {
        "font.size": 8,
        "axes.titlesize": 8,
        "axes.labelsize": 8,
        "legend.fontsize": 7,
        "xtick.labelsize": 7,
        "ytick.labelsize": 7,
        "axes.grid": True,
        "grid.alpha": 0.3,
        "savefig.dpi": 200,
        "figure.dpi": 100,
    }
)


def _save(fig, out: Path, name: str) -> list[Path]:
    out.mkdir(parents=True, exist_ok=True)
    paths = []
    try:
        safe_name(name)  # a figure's name may hold a label read from the data
    except ValueError:
        plt.close(fig)
        raise
    for ext in ("png", "pdf"):
        p = out / f"{name}.{ext}"
        fig.savefig(p, bbox_inches="tight")
        paths.append(p)
    plt.close(fig)
    return paths


def _label(row) -> str:
    return row.get("step_label") or f"{row['step_height_h']:g}h"
