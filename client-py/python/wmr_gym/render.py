"""Drawing an episode: robot, its path, the baseline reference and the goal (matplotlib Agg).

``rgb_array`` renders off-screen into a NumPy image; ``human`` shows the same figure in a
window when matplotlib has an interactive backend (on a headless machine it only draws).
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

from . import _core

_COL = {name: i for i, name in enumerate(_core.STATE_COLUMNS)}


class Renderer:
    """Keeps the state history of one episode and draws it."""

    def __init__(self, mode: str, fps: int) -> None:
        import matplotlib

        if mode == "rgb_array":
            from matplotlib.backends.backend_agg import FigureCanvasAgg
            from matplotlib.figure import Figure

            self._fig = Figure(figsize=(5, 5), dpi=100)
            FigureCanvasAgg(self._fig)
            self._plt: Any = None
        else:
            import matplotlib.pyplot as plt

            self._plt = plt
            self._fig = plt.figure(figsize=(5, 5), dpi=100)
            self._interactive = matplotlib.get_backend().lower() not in {"agg", "pdf", "svg", "ps"}
        self.mode = mode
        self.fps = fps
        self._ax = self._fig.add_subplot(1, 1, 1)
        self._rows: list[NDArray[np.float64]] = []
        self._info: dict[str, Any] = {}

    def reset(self, info: dict[str, Any], state: NDArray[np.float64]) -> None:
        """Starts a new episode from its reset info and first state row."""
        self._info = info
        self._rows = [np.array(state, dtype=np.float64)]

    def add(self, state: NDArray[np.float64]) -> None:
        """Appends the state after a step."""
        self._rows.append(np.array(state, dtype=np.float64))

    def draw(self) -> NDArray[np.uint8] | None:
        """Draws the episode so far; returns the image in rgb_array mode."""
        ax = self._ax
        ax.clear()
        if self._rows:
            s = np.vstack(self._rows)
            ax.plot(s[:, _COL["zd_x"]], s[:, _COL["zd_y"]], "--", color="tab:orange", lw=1.2,
                    label="reference $z^d$")
            ax.plot(s[:, _COL["z_x"]], s[:, _COL["z_y"]], color="tab:green", lw=0.8,
                    label="virtual point $z$")
            ax.plot(s[:, _COL["x"]], s[:, _COL["y"]], color="tab:blue", lw=1.5, label="centre")
            x, y, th = s[-1, _COL["x"]], s[-1, _COL["y"]], s[-1, _COL["theta"]]
            self._robot(ax, x, y, th, "tab:blue")
            ax.set_title(f"t = {s[-1, _COL['t']]:.2f} s")
        goal = self._info.get("goal")
        if goal is not None:
            self._robot(ax, goal[0], goal[1], goal[2], "tab:red", hollow=True)
        ax.set_aspect("equal", adjustable="datalim")
        ax.set_xlabel("x (m)")
        ax.set_ylabel("y (m)")
        ax.grid(True, lw=0.3)
        ax.legend(loc="upper right", fontsize=7)
        self._fig.canvas.draw()
        if self.mode == "rgb_array":
            buf = np.asarray(self._fig.canvas.buffer_rgba())
            return np.array(buf[:, :, :3], dtype=np.uint8)
        if self._interactive:
            self._plt.pause(1.0 / self.fps)
        return None

    @staticmethod
    def _robot(ax: Any, x: float, y: float, th: float, color: str, hollow: bool = False) -> None:
        """A triangle at (x, y) pointing along heading `th`, 0.3 m long."""
        r = 0.15
        pts = np.array([[2 * r, 0.0], [-r, 0.8 * r], [-r, -0.8 * r]])
        c, s = np.cos(th), np.sin(th)
        world = pts @ np.array([[c, s], [-s, c]]) + np.array([x, y])
        from matplotlib.patches import Polygon

        ax.add_patch(Polygon(world, closed=True, fill=not hollow, ec=color,
                             fc=color if not hollow else "none", lw=1.5))

    def close(self) -> None:
        """Frees the figure."""
        if self._plt is not None:
            self._plt.close(self._fig)
