"""Rendering of the IRS envs with matplotlib (Agg, no window unless ``"human"``).

:class:`Renderer` draws one env of a :class:`~irs_gym.envs.core.YawTrackingCore`
into a ``(480, 640, 3)`` uint8 frame:

* without the treadmill: the car from above, heading up, with its front and
  rear wheels at their steer angles, next to the last
  :data:`TRACE_SECONDS` seconds of yaw rate, reference yaw rate and commands;
* on the treadmill: the belt from above (axes in metres) with the car at its
  pose, its wheels at their steer angles, the three-link sensor arm from its
  base to the car, the target path ahead of and behind the car, and the same
  traces.

Frame rate
----------
Every control step is one frame: an env's ``metadata["render_fps"]`` is
``1 / control_period`` (100 frames/s at the default 10 ms), so a video
written from its frames (Gymnasium's ``RecordVideo``) plays in simulated real
time. ``"human"`` mode paces the steps to the wall clock (:class:`RealTimeClock`)
and drops the window updates it has no time for, so the window also plays in
real time.

Cost
----
One figure is built per renderer; a frame moves its artists (``set_data``,
``set_xy``) and blits them onto a cached background (the axes, ticks and
labels, redrawn only when a trace's y-limits change). The y-limits of the
traces are a function of the traces on screen (rounded outward to a 1-2-5
step), so a frame depends only on the env's state: the same seed gives the
same frames.

Nothing here runs unless an env renders: the core keeps its traces only
when the env has a ``render_mode``.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from typing import TYPE_CHECKING, Any

import gymnasium as gym
import numpy as np
from matplotlib.artist import Artist
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.collections import LineCollection
from matplotlib.figure import Figure
from matplotlib.patches import FancyArrowPatch, Polygon, Rectangle
from numpy.typing import NDArray

from irs_gym.dynamics import sensor_arm
from irs_gym.envs.lateral_driver import path_samples

if TYPE_CHECKING:
    from irs_gym.envs.core import YawTrackingCore

__all__ = [
    "FRAME_SHAPE",
    "TRACE_SECONDS",
    "RealTimeClock",
    "Renderer",
    "trace_steps",
]

FRAME_SHAPE = (480, 640, 3)
"""Shape of an ``rgb_array`` frame (height, width, RGB)."""

TRACE_SECONDS = 3.0
"""Length of the yaw-rate traces shown [s]."""

_PATH_SECONDS = 0.5
"""The target path is drawn this far behind and ahead of the car [s]."""

_STRIPE_SPACING = 0.3
"""Distance between the belt's stripes [m]."""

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


def _limits(*series: NDArray[np.float64]) -> tuple[float, float]:
    # y-limits of a trace axes: the finite data, rounded outward to a 1-2-5 step with a
    # small margin (a function of the data on screen only, so frames are reproducible).
    data = np.concatenate(series)
    data = data[np.isfinite(data)]
    if data.size == 0:
        return (-1.0, 1.0)
    lo, hi = float(data.min()), float(data.max())
    span = max(hi - lo, 0.1 * max(abs(lo), abs(hi)), 1e-3)
    raw = span / 4.0
    decade = 10.0 ** math.floor(math.log10(raw))
    step = next(m * decade for m in (1.0, 2.0, 5.0, 10.0) if m * decade >= raw * (1 - 1e-9))
    return (step * math.floor(lo / step - 0.1), step * math.ceil(hi / step + 0.1))


class RealTimeClock:
    """Pace a ``"human"`` window to simulated time, dropping frames when behind.

    Parameters
    ----------
    period : float
        Simulated time per frame [s] (the control period).
    clock : callable, optional
        Wall clock [s]. Default :func:`time.perf_counter`.
    wait : callable, optional
        Waits the given seconds (a GUI's event loop, so that the window stays
        responsive). Default :func:`time.sleep`.
    """

    def __init__(
        self,
        period: float,
        clock: Callable[[], float] = time.perf_counter,
        wait: Callable[[float], Any] = time.sleep,
    ) -> None:
        self.period = float(period)
        self._clock = clock
        self._wait = wait
        self._origin: float | None = None
        self._last = -math.inf

    def due(self, sim_time: float) -> bool:
        """Whether to draw the frame at ``sim_time``: not more than one frame behind.

        A ``sim_time`` that goes back (a reset) restarts the clock.

        Parameters
        ----------
        sim_time : float
            Simulated time of the frame since the episode started [s].

        Returns
        -------
        bool
            ``True`` when the wall clock is at most one period past the frame.
        """
        now = self._clock()
        if self._origin is None or sim_time < self._last:
            self._origin = now - sim_time
        self._last = sim_time
        return now - (self._origin + sim_time) <= self.period

    def wait_for(self, sim_time: float) -> None:
        """Wait until the wall clock reaches ``sim_time`` (no wait when behind).

        Parameters
        ----------
        sim_time : float
            Simulated time of the frame just shown [s].
        """
        if self._origin is None:
            return
        ahead = self._origin + sim_time - self._clock()
        if ahead > 0.0:
            self._wait(ahead)


class _Car:
    # The artists of one car: body, four wheels, heading arrow.
    def __init__(self, ax: Any) -> None:
        self.body = Polygon(
            np.zeros((4, 2)), closed=True, facecolor="#4c72b0", edgecolor="black", alpha=0.8
        )
        self.wheels = [Polygon(np.zeros((4, 2)), closed=True, facecolor="black") for _ in range(4)]
        self.arrow = FancyArrowPatch(
            (0.0, 0.0), (0.0, 0.0), arrowstyle="->", color="white", mutation_scale=10
        )
        for patch in (self.body, *self.wheels, self.arrow):
            ax.add_patch(patch)

    @property
    def artists(self) -> list[Artist]:
        return [self.body, *self.wheels, self.arrow]

    def update(
        self,
        vehicle: Any,
        scale: float,
        x: float,
        y: float,
        heading: float,
        front: float,
        rear: float,
    ) -> None:
        body = vehicle.body
        a, b = vehicle.chassis.cg_to_front, vehicle.chassis.cg_to_rear
        center = np.array([x, y])
        self.body.set_xy(_rectangle(center, scale * body.length, scale * body.width, heading))
        wheel_len, wheel_w = 0.28 * body.width * scale, 0.12 * body.width * scale
        track = 0.42 * body.width * scale
        wheels = iter(self.wheels)
        for offset, steer in ((a * scale, front), (-b * scale, rear)):
            for side in (track, -track):
                local = _rotate(np.array([[offset, side]]), heading)[0]
                next(wheels).set_xy(_rectangle(center + local, wheel_len, wheel_w, heading + steer))
        tip = center + _rotate(np.array([[0.6 * body.length * scale, 0.0]]), heading)[0]
        self.arrow.set_positions(tuple(center), tuple(tip))


class Renderer:
    """Draw frames of one core's envs.

    One figure per renderer: a frame updates its artists and blits them onto a
    cached background (see the module docs).

    Parameters
    ----------
    core : YawTrackingCore
        The core to draw (must keep traces).
    human : bool, optional
        Show the frames in a matplotlib window, paced to simulated time (when
        an interactive backend is available; otherwise warn once and draw
        nothing).
    """

    def __init__(self, core: YawTrackingCore, human: bool = False) -> None:
        self.core = core
        self.treadmill = core.stages.world is not None
        height, width, _ = FRAME_SHAPE
        self.figure = Figure(figsize=(width / 100, height / 100), dpi=100)
        self.canvas = FigureCanvasAgg(self.figure)
        box = (0.1, 0.1, 0.46, 0.84) if self.treadmill else (0.04, 0.08, 0.5, 0.86)
        self.view = self.figure.add_axes(box)
        self.trace_axes = self.figure.add_axes((0.65, 0.55, 0.32, 0.39))
        self.command_axes = self.figure.add_axes((0.65, 0.08, 0.32, 0.35))
        self._dynamic: list[Artist] = []
        if self.treadmill:
            self._setup_treadmill()
        else:
            self._setup_car_view()
        self._setup_traces()
        for artist in self._dynamic:
            artist.set_animated(True)
        self._limits_key: tuple[tuple[float, float], tuple[float, float]] | None = None
        self._background: Any = None
        self._window = None
        self._clock: RealTimeClock | None = None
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
                self._clock = RealTimeClock(core.dt, wait=self._pump)
        self._human = human

    # -------------------------------------------------------------- setup
    def _text(self, ax: Any, x: float, y: float, **kw: Any) -> Any:
        text = ax.text(x, y, "", transform=ax.transAxes, fontsize=8, **kw)
        self._dynamic.append(text)
        return text

    def _setup_car_view(self) -> None:
        ax = self.view
        # Drawn in units of 0.8 body lengths, so that the limits do not depend on the car.
        ax.set_xlim(-1.0, 1.0)
        ax.set_ylim(-1.0, 1.0)
        ax.set_aspect("equal")
        ax.set_xticks([])
        ax.set_yticks([])
        self._car = _Car(ax)
        self._dynamic += self._car.artists
        self._title = self._text(ax, 0.5, 1.02, ha="center", va="bottom")
        self._yaw_text = self._text(ax, 0.02, 0.02)

    def _setup_treadmill(self) -> None:
        core = self.core
        tm = core.stages.world
        assert tm is not None  # (the caller checked)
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
        self._stripes = LineCollection([], colors="#bdbdbd", linewidths=0.8)
        ax.add_collection(self._stripes)
        (self._path,) = ax.plot([], [], color="#dd8452", lw=2, label="target path")
        self._arm = (
            sensor_arm.SensorArmParams()
            if core.config.sensor.arm is None
            else (core.config.sensor.arm)
        )
        (self._arm_line,) = ax.plot([], [], "-o", color="#55a868", lw=2, ms=3, label="sensor arm")
        self._car = _Car(ax)
        margin = 0.2
        ax.set_xlim(-belt.half_length - margin, belt.half_length + margin)
        base_y = self._arm.base_position[1]
        ax.set_ylim(min(-belt.half_width, base_y) - margin, max(belt.half_width, base_y) + margin)
        ax.set_aspect("equal")
        ax.tick_params(labelsize=7)
        ax.set_xlabel("x along the belt [m]", fontsize=7)
        ax.set_ylabel("y across the belt [m]", fontsize=7)
        # The legends sit outside the data, in the static background.
        ax.legend(
            loc="upper center", bbox_to_anchor=(0.5, -0.17), ncol=2, fontsize=6, frameon=False
        )
        self._dynamic += [self._stripes, self._path, self._arm_line, *self._car.artists]
        self._title = self._text(ax, 0.5, 1.02, ha="center", va="bottom")

    def _setup_traces(self) -> None:
        n = self.core.keep_traces
        t = (np.arange(n) - (n - 1)) * self.core.dt
        self._t = t
        ax = self.trace_axes
        (r_ref,) = ax.plot(t, np.full(n, np.nan), color="#dd8452", lw=1.5, label="r_ref")
        (r,) = ax.plot(t, np.full(n, np.nan), color="#4c72b0", lw=1.0, label="r")
        ax.set_ylabel("yaw rate [rad/s]", fontsize=7)
        ax.tick_params(labelsize=7)
        ax.set_xlim(t[0], 0.0)
        ax2 = self.command_axes
        (front,) = ax2.plot(t, np.full(n, np.nan), color="#55a868", lw=1.0, label="front")
        (rear,) = ax2.plot(t, np.full(n, np.nan), color="#c44e52", lw=1.0, label="rear")
        ax2.set_ylabel("command [V]", fontsize=7)
        ax2.set_xlabel("time [s]", fontsize=7)
        ax2.tick_params(labelsize=7)
        ax2.set_xlim(t[0], 0.0)
        self._trace_lines = (r, r_ref, front, rear)
        for axes in (ax, ax2):
            axes.legend(
                fontsize=6, loc="lower right", bbox_to_anchor=(1.0, 1.0), ncol=2, frameon=False
            )
        self._dynamic += [r_ref, r, front, rear]

    # --------------------------------------------------------------- draw
    def draw(self, index: int) -> NDArray[np.uint8] | None:
        """Draw env ``index``; return the frame.

        In ``"human"`` mode the frame goes to the window instead, when the
        window is not behind simulated time, and the call then waits until
        the wall clock reaches the frame's simulated time; it returns
        ``None`` (and draws nothing when no window could be opened).

        Parameters
        ----------
        index : int
            Env index in the core.

        Returns
        -------
        ndarray of uint8, shape (480, 640, 3), or None
            The frame (``None`` in ``"human"`` mode).
        """
        if not self._human:
            return self._frame(index)
        if self._window is None or self._clock is None:
            return None
        sim_time = float(self.core.steps[index]) * self.core.dt
        if self._clock.due(sim_time):
            self._show(self._frame(index))
        self._clock.wait_for(sim_time)
        return None

    def _frame(self, i: int) -> NDArray[np.uint8]:
        if self.treadmill:
            self._update_treadmill(i)
        else:
            self._update_car_view(i)
        key = self._update_traces(i)
        if key != self._limits_key or self._background is None:
            self.trace_axes.set_ylim(*key[0])
            self.command_axes.set_ylim(*key[1])
            self.canvas.draw()  # the static artists only (the others are animated)
            self._background = self.canvas.copy_from_bbox(self.figure.bbox)
            self._limits_key = key
        else:
            self.canvas.restore_region(self._background)
        for artist in self._dynamic:
            self.figure.draw_artist(artist)
        return np.asarray(self.canvas.buffer_rgba())[:, :, :3].copy()

    def _update_car_view(self, i: int) -> None:
        core = self.core
        angles = core.plant.steer_angles[i]
        state = core.plant.state[i]
        vehicle = core.plant.vehicles[i]
        scale = 1.0 / (0.8 * vehicle.body.length)
        self._car.update(vehicle, scale, 0.0, 0.0, math.pi / 2, float(angles[0]), float(angles[1]))
        self._title.set_text(
            f"U {core.speed[i]:.2f} m/s   front {math.degrees(angles[0]):+.1f} deg   "
            f"rear {math.degrees(angles[1]):+.1f} deg"
        )
        self._yaw_text.set_text(f"r {state[1]:+.3f} rad/s")

    def _update_treadmill(self, i: int) -> None:
        core = self.core
        tm = core.stages.world
        assert tm is not None  # (a treadmill renderer)
        belt = tm.config.belt
        travel = 0.0 if core.steps[i] == 0 else float(tm.belt[1, i]) * core.steps[i] * core.dt
        xs = np.arange(-belt.half_length, belt.half_length, _STRIPE_SPACING)
        xs = belt.half_length - ((belt.half_length - xs + travel) % belt.length)
        self._stripes.set_segments([((x, -belt.half_width), (x, belt.half_width)) for x in xs])
        pose = tm.pose[i]
        # Target path: behind and ahead of the car, placed where the belt carries it.
        k = int(core.steps[i])
        reach = round(_PATH_SECONDS / core.dt)
        cols = np.arange(max(0, k - reach), k + reach + 1)
        self._path.set_data(
            pose[0] + (cols - k) * core.dt * float(core.speed[i]),
            path_samples(core.streams, i, cols, core.dt)[:, 0],
        )
        # Sensor arm from its base to the car.
        arm = self._arm
        q = sensor_arm.inverse_kinematics(arm, pose[None, :], strict=False)[0]
        if np.all(np.isfinite(q)):
            base = np.array(arm.base_position)
            phi = np.cumsum(q)
            joints = [base]
            for length, angle in zip(arm.link_lengths, phi, strict=True):
                joints.append(joints[-1] + length * np.array([math.cos(angle), math.sin(angle)]))
            joints_arr = np.array(joints)
            self._arm_line.set_data(joints_arr[:, 0], joints_arr[:, 1])
        else:
            self._arm_line.set_data([], [])
        angles = core.plant.steer_angles[i]
        self._car.update(
            core.plant.vehicles[i],
            1.0,
            float(pose[0]),
            float(pose[1]),
            float(pose[2]),
            float(angles[0]),
            float(angles[1]),
        )
        self._title.set_text(
            f"belt {tm.belt[1, i]:.2f} m/s   U {core.speed[i]:.2f} m/s   "
            f"t {core.steps[i] * core.dt:.2f} s"
        )

    def _update_traces(self, i: int) -> tuple[tuple[float, float], tuple[float, float]]:
        tr = self.core.traces[i]
        for line, row in zip(self._trace_lines, tr, strict=True):
            line.set_ydata(row)
        return (_limits(tr[0], tr[1]), _limits(tr[2], tr[3]))

    # ------------------------------------------------------------- window
    def _pump(self, seconds: float) -> None:
        # Wait while the window handles its events (a closed window: just wait).
        if self._window is not None and self._plt.fignum_exists(self._window.number):
            self._window.canvas.start_event_loop(seconds)
        else:
            time.sleep(seconds)

    def _show(self, frame: NDArray[np.uint8]) -> None:
        plt = self._plt
        if self._image is None or not plt.fignum_exists(self._window.number):
            self._window = plt.figure("irs-gym")
            self._window.clf()
            ax = self._window.add_axes((0, 0, 1, 1))
            ax.axis("off")
            self._image = ax.imshow(frame)
            plt.show(block=False)
        else:
            self._image.set_data(frame)
        self._window.canvas.draw_idle()
        self._window.canvas.flush_events()

    def close(self) -> None:
        """Close the window, if one is open."""
        if self._window is not None:
            self._plt.close(self._window)
            self._window = None
