"""Rendering of the IRS envs with matplotlib (Agg, no window unless ``"human"``).

:class:`Renderer` draws one env of a :class:`~irs_gym.envs.core.YawTrackingCore`
into a ``(480, 640, 3)`` uint8 frame:

* without the treadmill: the car from above, heading up, with its front and
  rear wheels at their steer angles, next to the last
  :data:`TRACE_SECONDS` seconds of yaw rate, reference yaw rate and commands;
* on the treadmill: the belt from above with the car at its pose, its wheels
  at their steer angles, the three-link sensor arm from its base to the car,
  the target path ahead of and behind the car, and the same traces.

Nothing here runs unless an env renders: the core keeps its traces only
when the env has a ``render_mode``.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import gymnasium as gym
import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.patches import Polygon, Rectangle
from numpy.typing import NDArray

from irs_gym.dynamics import sensor_arm
from irs_gym.envs.lateral_driver import path_samples

if TYPE_CHECKING:
    from irs_gym.envs.core import YawTrackingCore

__all__ = ["FRAME_SHAPE", "TRACE_SECONDS", "Renderer", "trace_steps"]

FRAME_SHAPE = (480, 640, 3)
"""Shape of an ``rgb_array`` frame (height, width, RGB)."""

TRACE_SECONDS = 3.0
"""Length of the yaw-rate traces shown [s]."""

_PATH_SECONDS = 0.5
"""The target path is drawn this far behind and ahead of the car [s]."""

_NON_INTERACTIVE = {"agg", "cairo", "pdf", "pgf", "ps", "svg", "template"}


def trace_steps(control_period: float) -> int:
    """Control steps of the traces a rendering core keeps (``TRACE_SECONDS``, at least 2).

    Parameters
    ----------
    control_period : float
        The env's control period [s].

    Returns
    -------
    int
        ``keep_traces`` of :class:`~irs_gym.envs.core.YawTrackingCore`.
    """
    return max(2, round(TRACE_SECONDS / control_period))


def _rotate(points: NDArray[np.float64], angle: float) -> NDArray[np.float64]:
    c, s = math.cos(angle), math.sin(angle)
    return points @ np.array([[c, s], [-s, c]])


def _rectangle(
    center: NDArray[np.float64], length: float, width: float, angle: float
) -> NDArray[np.float64]:
    local = 0.5 * np.array([[length, width], [length, -width], [-length, -width], [-length, width]])
    return center + _rotate(local, angle)


class Renderer:
    """Draw frames of one core's envs.

    Parameters
    ----------
    core : YawTrackingCore
        The core to draw (must keep traces).
    human : bool, optional
        Also show each frame in a matplotlib window (when an interactive
        backend is available; otherwise warn once and only return frames).
    """

    def __init__(self, core: YawTrackingCore, human: bool = False) -> None:
        self.core = core
        height, width, _ = FRAME_SHAPE
        self.figure = Figure(figsize=(width / 100, height / 100), dpi=100)
        self.canvas = FigureCanvasAgg(self.figure)
        self.view = self.figure.add_axes((0.04, 0.08, 0.5, 0.86))
        self.trace_axes = self.figure.add_axes((0.63, 0.55, 0.34, 0.39))
        self.command_axes = self.figure.add_axes((0.63, 0.08, 0.34, 0.35))
        self._window = None
        if human:
            import matplotlib.pyplot as plt

            if plt.get_backend().lower() in _NON_INTERACTIVE:
                gym.logger.warn(
                    f"render_mode='human' needs an interactive matplotlib backend, "
                    f"found {plt.get_backend()!r} (headless?): no window is shown"
                )
            else:
                self._plt = plt
                self._window = plt.figure("irs-gym")
                self._image = None

    # --------------------------------------------------------------- draw
    def draw(self, index: int) -> NDArray[np.uint8]:
        """Draw env ``index``; return the frame (and show it in ``"human"`` mode).

        Parameters
        ----------
        index : int
            Env index in the core.

        Returns
        -------
        ndarray of uint8, shape (480, 640, 3)
            The frame.
        """
        core = self.core
        self.view.cla()
        if core.stages.world is not None:
            self._draw_treadmill(index)
        else:
            self._draw_car_view(index)
        self._draw_traces(index)
        self.canvas.draw()
        frame = np.asarray(self.canvas.buffer_rgba())[:, :, :3].copy()
        if self._window is not None:
            self._show(frame)
        return frame

    def _car(self, i: int, x: float, y: float, heading: float, front: float, rear: float) -> None:
        # Env i's body, wheels at their steer angles, and an arrow along the heading.
        ax = self.view
        vehicle = self.core.plant.vehicles[i]
        body = vehicle.body
        a, b = vehicle.chassis.cg_to_front, vehicle.chassis.cg_to_rear
        center = np.array([x, y])
        ax.add_patch(
            Polygon(
                _rectangle(center, body.length, body.width, heading),
                closed=True,
                facecolor="#4c72b0",
                edgecolor="black",
                alpha=0.8,
            )
        )
        wheel_len, wheel_w = 0.28 * body.width, 0.12 * body.width
        track = 0.42 * body.width
        for offset, steer in ((a, front), (-b, rear)):
            for side in (track, -track):
                local = _rotate(np.array([[offset, side]]), heading)[0]
                ax.add_patch(
                    Polygon(
                        _rectangle(center + local, wheel_len, wheel_w, heading + steer),
                        closed=True,
                        facecolor="black",
                    )
                )
        tip = center + _rotate(np.array([[0.6 * body.length, 0.0]]), heading)[0]
        ax.annotate("", tip, center, arrowprops={"arrowstyle": "->", "color": "white"})

    def _draw_car_view(self, i: int) -> None:
        core = self.core
        ax = self.view
        angles = core.plant.steer_angles[i]
        state = core.plant.state[i]
        body = core.plant.vehicles[i].body
        self._car(i, 0.0, 0.0, math.pi / 2, float(angles[0]), float(angles[1]))
        half = 0.8 * body.length
        ax.set_xlim(-half, half)
        ax.set_ylim(-half, half)
        ax.set_aspect("equal")
        ax.set_xticks([])
        ax.set_yticks([])
        ax.set_title(
            f"U {core.speed[i]:.2f} m/s   front {math.degrees(angles[0]):+.1f} deg   "
            f"rear {math.degrees(angles[1]):+.1f} deg",
            fontsize=8,
        )
        ax.text(0.02, 0.02, f"r {state[1]:+.3f} rad/s", transform=ax.transAxes, fontsize=8)

    def _draw_treadmill(self, i: int) -> None:
        core = self.core
        tm = core.stages.world
        assert tm is not None
        ax = self.view
        belt = tm.config.belt
        ax.add_patch(
            Rectangle(
                (-belt.half_length, -belt.half_width),
                belt.length,
                belt.width,
                facecolor="#d9d9d9",
                edgecolor="black",
            )
        )
        # Stripes moving with the belt show its travel.
        travel = 0.0 if core.steps[i] == 0 else float(tm.belt[1, i]) * core.steps[i] * core.dt
        for x in np.arange(-belt.half_length, belt.half_length, 0.3):
            xs = belt.half_length - ((belt.half_length - x + travel) % belt.length)
            ax.plot([xs, xs], [-belt.half_width, belt.half_width], color="#bdbdbd", lw=0.8)
        pose = tm.pose[i]
        # Target path: behind and ahead of the car, placed where the belt carries it.
        k = int(core.steps[i])
        reach = round(_PATH_SECONDS / core.dt)
        cols = np.arange(max(0, k - reach), k + reach + 1)
        xs = pose[0] + (cols - k) * core.dt * float(core.speed[i])
        target = path_samples(core.streams, i, cols, core.dt)[:, 0]
        ax.plot(xs, target, color="#dd8452", lw=2, label="target path")
        # Sensor arm from its base to the car.
        arm = core.config.sensor.arm or sensor_arm.SensorArmParams()
        q = sensor_arm.inverse_kinematics(arm, pose[None, :], strict=False)[0]
        if np.all(np.isfinite(q)):
            base = np.array(arm.base_position)
            phi = np.cumsum(q)
            joints = [base]
            for length, angle in zip(arm.link_lengths, phi, strict=True):
                joints.append(joints[-1] + length * np.array([math.cos(angle), math.sin(angle)]))
            joints_arr = np.array(joints)
            ax.plot(
                joints_arr[:, 0],
                joints_arr[:, 1],
                "-o",
                color="#55a868",
                lw=2,
                ms=3,
                label="sensor arm",
            )
        angles = core.plant.steer_angles[i]
        self._car(
            i, float(pose[0]), float(pose[1]), float(pose[2]), float(angles[0]), float(angles[1])
        )
        margin = 0.2
        ax.set_xlim(-belt.half_length - margin, belt.half_length + margin)
        base_y = arm.base_position[1]
        ax.set_ylim(min(-belt.half_width, base_y) - margin, max(belt.half_width, base_y) + margin)
        ax.set_aspect("equal")
        ax.tick_params(labelsize=7)
        ax.set_title(
            f"belt {tm.belt[1, i]:.2f} m/s   U {core.speed[i]:.2f} m/s   "
            f"t {core.steps[i] * core.dt:.2f} s",
            fontsize=8,
        )
        ax.legend(loc="lower right", fontsize=6)

    def _draw_traces(self, i: int) -> None:
        core = self.core
        tr = core.traces[i]
        t = (np.arange(tr.shape[1]) - (tr.shape[1] - 1)) * core.dt
        ax = self.trace_axes
        ax.cla()
        ax.plot(t, tr[1], color="#dd8452", lw=1.5, label="r_ref")
        ax.plot(t, tr[0], color="#4c72b0", lw=1.0, label="r")
        ax.set_ylabel("yaw rate [rad/s]", fontsize=7)
        ax.tick_params(labelsize=7)
        ax.legend(fontsize=6, loc="upper left")
        ax.set_xlim(t[0], 0.0)
        ax2 = self.command_axes
        ax2.cla()
        ax2.plot(t, tr[2], color="#55a868", lw=1.0, label="front")
        ax2.plot(t, tr[3], color="#c44e52", lw=1.0, label="rear")
        ax2.set_ylabel("command [V]", fontsize=7)
        ax2.set_xlabel("time [s]", fontsize=7)
        ax2.tick_params(labelsize=7)
        ax2.legend(fontsize=6, loc="upper left")
        ax2.set_xlim(t[0], 0.0)

    # ------------------------------------------------------------- window
    def _show(self, frame: NDArray[np.uint8]) -> None:
        plt = self._plt
        if self._image is None or not plt.fignum_exists(self._window.number):
            self._window = plt.figure("irs-gym")
            self._window.clf()
            ax = self._window.add_axes((0, 0, 1, 1))
            ax.axis("off")
            self._image = ax.imshow(frame)
        else:
            self._image.set_data(frame)
        plt.pause(1.0 / 1000.0)

    def close(self) -> None:
        """Close the window, if one is open."""
        if self._window is not None:
            self._plt.close(self._window)
            self._window = None
