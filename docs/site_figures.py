"""Draw docs/site-features.png: each feature of a site as a map and a section.

Run from the repository: ``.venv/bin/python docs/site_figures.py`` (the test suite
runs it into a temporary directory, so it keeps working).
"""

from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np

from loadersim.output.figures import pyplot
from loadersim.site.site import flat_site
from loadersim.site.site_features import feature_row

#: (title, kind, table in file units, the section: start point, direction [deg], length)
FEATURES = [
    ("[[bump]]", "bump",
     {"x_m": 0, "y_m": 0, "angle_deg": 30, "length_m": 0.9, "width_m": 3, "height_m": 0.08},
     (-1.0, 30.0, 2.0)),
    ("[[pothole]]", "pothole",
     {"x_m": 0, "y_m": 0, "diameter_m": 0.8, "depth_m": 0.1}, (-0.6, 0.0, 1.2)),
    ("[[kerb]]", "kerb",
     {"x_m": 0, "y_m": 0, "angle_deg": 0, "length_m": 3, "height_m": 0.15,
      "transition_m": 0.03}, (0.0, -90.0, 2.0)),
    ("[[ramp]]", "ramp",
     {"x_m": 0, "y_m": 0, "angle_deg": 0, "length_m": 4, "rise_m": 0.6, "width_m": 2.5,
      "top_m": 2, "down_m": 3, "blend_m": 0.5}, (-1.0, 0.0, 11.0)),
]  # fmt: skip

#: The map window of each feature (x_min, x_max, y_min, y_max) [m].
WINDOWS = [(-2, 2, -2, 2), (-0.8, 0.8, -0.8, 0.8), (-2, 2, -1.5, 1.5), (-1, 10, -2.5, 2.5)]


def draw(path) -> Path:
    """Write the figure to ``path`` (PNG, 80 dpi); returns the path."""
    plt = pyplot()
    fig, axes = plt.subplots(2, 4, figsize=(13, 5.2), layout="constrained")
    for col, ((title, kind, table, (s0, ang, run)), win) in enumerate(
        zip(FEATURES, WINDOWS, strict=True)
    ):
        site = flat_site(features=feature_row(kind, table)[None, :])
        x = np.linspace(win[0], win[1], 240)
        y = np.linspace(win[2], win[3], 240)
        z = site.height(x[:, None], y[None, :])
        ax = axes[0, col]
        im = ax.imshow(z.T, origin="lower", extent=win, cmap="terrain", aspect="equal")
        fig.colorbar(im, ax=ax, shrink=0.8, label="height [m]")
        a = math.radians(ang)
        s = np.linspace(0.0, run, 800)
        sx, sy = (s0 * math.cos(a) + s * math.cos(a), s0 * math.sin(a) + s * math.sin(a))
        if kind == "kerb":  # across the line, from the low side to the high one
            sx, sy = np.zeros_like(s), -1.0 + s
        ax.plot(sx, sy, "k--", lw=0.8)
        ax.set(title=title, xlabel="x [m]", ylabel="y [m]")
        ax = axes[1, col]
        ax.plot(s, site.height(sx, sy), color="C0")
        ax.set(xlabel="distance along the dashed line [m]", ylabel="height [m]")
        ax.grid(alpha=0.3)
    fig.savefig(path, dpi=80)
    plt.close(fig)
    return Path(path)


if __name__ == "__main__":
    draw(sys.argv[1] if len(sys.argv) > 1 else Path(__file__).with_name("site-features.png"))
