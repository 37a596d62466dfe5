"""A live GGUI window for teaching demos: the run drawn as it goes, keys and sliders.

Keys: space pause/resume, f next colour field, g gas faint/hidden/full, s screenshot,
r restart; sliders for We, x and Delta restart the run with the new values.
The vertex positions, colours and radii are filled from the particle pool by a Taichi kernel,
so nothing per particle goes through the host. Needs Vulkan (Debian: mesa-vulkan-drivers gives
a software one) and, for a visible window, a display (xvfb-run gives a virtual one).
"""


import ctypes.util
import glob
import os
from collections.abc import Callable
from pathlib import Path

import numpy as np
import taichi as ti

from . import config as config_mod
from .config import ConfigError
from .render import CATEGORIES, FIELDS, category_limits, colormap
from .schedule import Callback
from .state import LIQUID, ParticleState

FIELD_NAMES = tuple(FIELDS)  # velocity, pressure, phase, drop
BAR, BAR_X, BAR_Y = 32, (0.965, 0.98), (0.15, 0.65)  # colour bar: quads, x and y in the frame
GAS = ("faint", "hide", "show")
ARROW_EVERY, ARROW_D = 7, 0.3  # velocity arrows: one liquid particle in 7, 0.3 D per U


def why_not(show_window: bool = True) -> str:
    """Empty if a GGUI window can be opened here, else the reason in a few words."""
    if show_window and not os.environ.get("DISPLAY") and not os.environ.get("WAYLAND_DISPLAY"):
        return "no display (DISPLAY is not set)"
    if ctypes.util.find_library("vulkan") is None:
        return "no Vulkan loader (libvulkan)"
    icds = glob.glob("/usr/share/vulkan/icd.d/*.json") + glob.glob("/etc/vulkan/icd.d/*.json")
    if not icds and not os.environ.get("VK_ICD_FILENAMES"):
        return "no Vulkan driver (e.g. Debian's mesa-vulkan-drivers)"
    return ""


def limits(cfg, field: str) -> tuple[float, float]:
    """Fixed colour scales for a live run (the data of a whole run is not known yet)."""
    if field in CATEGORIES:
        return category_limits(field)
    return {"velocity": (0.0, 1.0), "pressure": (-0.5, 0.5)}[field]


@ti.data_oriented
class LiveView:
    """GGUI vertex fields (position in [0, 1]^2, colour, radius) filled from a pool."""

    def __init__(self, state: ParticleState, view: tuple[float, float, float, float]):
        self.state = state
        cap = state.capacity
        self.pos = ti.Vector.field(2, ti.f32, cap)
        self.col = ti.Vector.field(3, ti.f32, cap)
        self.rad = ti.field(ti.f32, cap)
        self.luts = ti.Vector.field(3, ti.f32, (len(FIELD_NAMES), 256))
        table = np.stack([colormap(f)(np.linspace(0, 1, 256))[:, :3]
                          for f in FIELD_NAMES]).astype(np.float32)
        self.luts.from_numpy(table)
        self.extent = tuple(float(v) for v in view)
        self.view = ti.Vector(list(self.extent))
        # the colour bar: a column of BAR quads at the right edge, coloured on the host
        k = np.arange(BAR + 1) / BAR
        y = BAR_Y[0] + (BAR_Y[1] - BAR_Y[0]) * k
        self.bar_pos = ti.Vector.field(2, ti.f32, 2 * (BAR + 1))
        self.bar_pos.from_numpy(np.stack([np.c_[np.full_like(y, BAR_X[0]), y],
                                          np.c_[np.full_like(y, BAR_X[1]), y]], 1)
                                .reshape(-1, 2).astype(np.float32))
        self.bar_col = ti.Vector.field(3, ti.f32, 2 * (BAR + 1))
        q = 2 * np.arange(BAR)[:, None] + np.array([0, 1, 2, 1, 3, 2])
        self.bar_idx = ti.field(ti.i32, 6 * BAR)
        self.bar_idx.from_numpy(q.ravel().astype(np.int32))
        self.bar_tables = {f: np.repeat(colormap(f)(k)[:, :3], 2, 0).astype(np.float32)
                           for f in FIELD_NAMES if f not in CATEGORIES}
        # velocity arrows: a segment from every ARROW_EVERY-th liquid particle (by id), ARROW_D
        # long per unit U (a particle's speed in U times ARROW_D is the arrow's length in D)
        self.arrow = ti.Vector.field(2, ti.f32, 2 * cap)

    @ti.func
    def _in_view(self, x):
        """A position [D] in the frame's [0, 1]^2."""
        v0 = self.view
        return ti.Vector([(x[0] - v0[0]) / (v0[1] - v0[0]), (x[1] - v0[2]) / (v0[3] - v0[2])])

    @ti.kernel
    def fill(self, field: ti.i32, lo: ti.f32, hi: ti.f32, gas: ti.i32):
        """gas: 0 faint, 1 hidden, 2 full colour."""
        P = ti.static(self.state.P)
        v0 = self.view
        for i in range(self.pos.shape[0]):
            self.pos[i] = ti.Vector([-1.0, -1.0], ti.f32)
            self.rad[i] = ti.f32(0.0)
        for i in range(self.state.n_active[None]):
            self.pos[i] = ti.cast(self._in_view(P[i].x), ti.f32)
            val = P[i].u.norm()
            if field == 1:
                val = P[i].p
            elif field == 2:
                val = ti.cast(P[i].phase, float)
            elif field == 3:
                val = ti.cast(P[i].tag, float)
            t = ti.min(ti.max((val - lo) / (hi - lo), 0.0), 1.0)
            c = self.luts[field, ti.cast(t * 255.0, ti.i32)]
            liquid = P[i].phase == LIQUID
            if not liquid and gas == 0:
                c = ti.f32(0.88) + ti.f32(0.12) * c  # faint: mostly white
            self.col[i] = c
            # disc diameter 1.45 spacings: a square lattice is covered without holes (its
            # diagonal gaps close at sqrt(2) spacings; 1.2 left 3-6 % white inside the drops)
            r = 0.725 * ti.sqrt(P[i].m / P[i].rho) / (v0[3] - v0[2])
            if liquid or gas != 1:
                self.rad[i] = ti.cast(r, ti.f32)

    @ti.kernel
    def fill_arrows(self):
        P = ti.static(self.state.P)
        for i in range(self.pos.shape[0]):
            self.arrow[2 * i] = ti.Vector([-1.0, -1.0], ti.f32)
            self.arrow[2 * i + 1] = ti.Vector([-1.0, -1.0], ti.f32)
        for i in range(self.state.n_active[None]):
            if P[i].phase == LIQUID and P[i].pid % ARROW_EVERY == 0:
                x = P[i].x
                self.arrow[2 * i] = ti.cast(self._in_view(x), ti.f32)
                self.arrow[2 * i + 1] = ti.cast(self._in_view(x + ARROW_D * P[i].u), ti.f32)

    def draw(self, canvas, field: str, clim: tuple[float, float], gas: str,
             arrows: bool = False) -> None:
        self.fill(FIELD_NAMES.index(field), clim[0], clim[1], GAS.index(gas))
        canvas.set_background_color((1.0, 1.0, 1.0))
        canvas.circles(self.pos, radius=0.002, per_vertex_color=self.col,
                       per_vertex_radius=self.rad)
        if arrows:
            self.fill_arrows()
            canvas.lines(self.arrow, width=0.004, color=(0.0, 0.0, 0.0))
        if field in self.bar_tables:
            self.bar_col.from_numpy(self.bar_tables[field])
            canvas.triangles(self.bar_pos, per_vertex_color=self.bar_col, indices=self.bar_idx)


def colour_bar_labels(gui, field: str, clim: tuple[float, float], res: tuple[int, int]) -> None:
    """The colour bar's quantity with its units and the values at its ends, in a box to its
    left (sized in pixels: GGUI's text does not scale with the window)."""
    if field in CATEGORIES:
        return
    w, h = 130 / res[0], 84 / res[1]
    with gui.sub_window("colour scale", BAR_X[0] - w - 0.005, 1.0 - BAR_Y[1], w, h) as g:
        g.text(FIELDS[field][0])
        g.text(f"top    {clim[1]:.3g}")
        g.text(f"bottom {clim[0]:.3g}")


def fitted_view(box: tuple[float, float], res: tuple[int, int], centre=None, height=None):
    """A view with the window's aspect: the whole box height, or ``height`` D round ``centre``."""
    H = height or box[1]
    W = H * res[0] / res[1]
    cx, cy = centre if centre is not None else (0.5 * box[0], 0.5 * box[1])
    return cx - W / 2, cx + W / 2, cy - H / 2, cy + H / 2


def to_rgb(window) -> np.ndarray:
    """The window's image as rows top to bottom, RGB uint8."""
    img = window.get_image_buffer_as_numpy()[..., :3]
    return (np.clip(np.flipud(np.transpose(img, (1, 0, 2))), 0, 1) * 255).astype(np.uint8)


def offscreen_frame(state: ParticleState, view, field: str, clim, res=(640, 400),
                    gas: str = "faint", arrows: bool = False) -> np.ndarray:
    """One frame drawn by GGUI with no window (software Vulkan works): RGB uint8."""
    window = ti.ui.Window("taichi-drops", res, show_window=False)
    lv = LiveView(state, view)
    lv.draw(window.get_canvas(), field, clim, gas, arrows)
    img = to_rgb(window)
    window.destroy()
    return img


class LiveWindow:
    """The window's frame as a callback of the run (after the analysis of the same instant):
    events, controls, drawing. While paused it keeps drawing without stepping; closing the
    window, a restart or ``max_frames`` stop the run (``restart`` then holds the new values)."""

    name = "live"

    def __init__(self, window, cfg, name: str, res, shots: Path,
                 max_frames: int | None = None, shown: bool = True):
        self.window, self.cfg, self.title, self.res = window, cfg, name, res
        self.canvas, self.gui = window.get_canvas(), window.get_gui()
        self.ui = dict(field=0, gas=0, paused=False, shot=0, msg="")
        self.params = dict(we=cfg.we, x=cfg.x, delta=cfg.delta)
        self.shots, self.max_frames = shots, max_frames
        self.shown = shown  # an offscreen window has no events
        self.frames = 0
        self.restart = None
        self.view: LiveView | None = None
        self.outcome = ""  # the run's outcome so far, shown in the controls

    @property
    def open(self) -> bool:
        return self.window.running and (self.max_frames is None or
                                        self.frames < self.max_frames)

    def __call__(self, sim) -> None:
        self.frame(sim)
        while self.open and self.ui["paused"] and self.restart is None:
            self.frame(sim)
        if not self.open or self.restart is not None:
            sim.stop("live window: " + ("restart" if self.restart is not None else "closed"))

    def frame(self, sim) -> None:
        """Events, controls and one drawn frame of ``sim``'s state."""
        ui, window = self.ui, self.window
        want_restart = False
        for e in window.get_events(ti.ui.PRESS) if self.shown else ():
            if e.key == ti.ui.SPACE:
                ui["paused"] = not ui["paused"]
            elif e.key == "f":
                ui["field"] = (ui["field"] + 1) % len(FIELD_NAMES)
            elif e.key == "g":
                ui["gas"] = (ui["gas"] + 1) % len(GAS)
            elif e.key == "s":  # saved once this frame is drawn (the buffer is blank before)
                ui["save"] = True
            elif e.key == "a":
                ui["arrows"] = not ui.get("arrows", False)
            elif e.key == "r":
                want_restart = True
            elif e.key == ti.ui.ESCAPE:
                window.running = False
        # sized in pixels (GGUI's widgets and text do not scale with the window)
        with self.gui.sub_window("controls", 0.01, 0.01, min(0.6, 320 / self.res[0]),
                                 min(0.6, 205 / self.res[1])) as w:
            p = self.params
            p["we"] = w.slider_float("We", p["we"], 1.0, 150.0)
            p["x"] = w.slider_float("x", p["x"], 0.0, 0.95)
            p["delta"] = w.slider_float("Delta", p["delta"], 0.25, 1.0)
            want_restart |= w.button("restart with these values")
            w.text(f"t = {sim.t:.2f} D/U   {self.outcome}")
            w.text(f"{FIELD_NAMES[ui['field']]} ({FIELDS[FIELD_NAMES[ui['field']]][0]}),"
                   f" gas {GAS[ui['gas']]}")
            w.text("space pause | f field | g gas | a arrows")
            w.text("s screenshot | r restart | esc quit")
            if ui["msg"]:
                w.text(ui["msg"])
        if want_restart:
            try:
                self.restart = config_mod.make(self.cfg, **self.params)
                ui["msg"] = ""
            except ConfigError as e:
                ui["msg"] = str(e)
        if self.view is None or self.view.state is not sim.state:  # a new run, or it grew
            self.view = LiveView(sim.state, fitted_view(self.cfg.box, self.res))
        field = FIELD_NAMES[ui["field"]]
        clim = limits(self.cfg, field)
        self.view.draw(self.canvas, field, clim, GAS[ui["gas"]], ui.get("arrows", False))
        colour_bar_labels(self.gui, field, clim, self.res)
        if ui.pop("save", False):
            ui["msg"] = f"saved {self.screenshot()}"
        if self.shown:  # an offscreen window is read back instead (show() would crash it)
            window.show()
        self.frames += 1

    def screenshot(self) -> Path:
        """The frame drawn so far (call after drawing, before ``show``) as the next PNG: the
        particles and the colour bar; GGUI leaves its text panels out of saved images."""
        path = self.shots / f"{self.title}-{self.ui['shot']:03d}.png"
        self.window.save_image(str(path))
        self.ui["shot"] += 1
        return path


def run_live(cfg, name: str, new_run: Callable, res=(1280, 720),
             max_frames: int | None = None, show_window: bool = True,
             shots: Path = Path(".")) -> int:
    """The interactive window: ``new_run(cfg, previous)`` makes the run (a :class:`CollisionRun` or
    anything with ``sim``, ``outcome`` and ``run(after=...)``), drawn at each analysis instant;
    it stays on screen after the run ends until closed. Returns the number of frames drawn."""
    window = ti.ui.Window(f"taichi-drops: {name}", res, vsync=True, show_window=show_window)
    live = LiveWindow(window, cfg, name, res, shots, max_frames, show_window)
    job = None
    while live.open:
        job = new_run(live.cfg, job)  # a restart reuses the last run's kernels where it can
        live.restart = None  # the view stays while the pool does (its kernel too)
        if live.ui["msg"].startswith("restarting"):
            live.ui["msg"] = ""

        def frame(sim, job=job) -> None:
            live.outcome = job.outcome.outcome if job.outcome else ""
            live(sim)

        job.run(after=[Callback(frame, every=live.cfg.analysis_interval, at_end=True,
                                name="live")])
        while live.open and live.restart is None:  # the run has ended: keep showing it
            live.frame(job.sim)
        if live.restart is not None:
            c = live.cfg = live.restart
            live.ui["msg"] = (f"restarting: We {c.we:g}, x {c.x:g}, Delta {c.delta:g} "
                              "...")
            live.frame(job.sim)  # on screen while the new run is built
    window.destroy()
    return live.frames
