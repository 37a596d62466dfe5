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
from pathlib import Path

import numpy as np
import taichi as ti

from . import config as config_mod
from .collision import CollisionRun
from .config import ConfigError
from .render import CATEGORIES, FIELDS, category_limits, colormap
from .state import LIQUID, ParticleState

FIELD_NAMES = tuple(FIELDS)  # velocity, pressure, phase, drop
GAS = ("faint", "hide", "show")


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

    @ti.kernel
    def fill(self, field: ti.i32, lo: ti.f32, hi: ti.f32, gas: ti.i32):
        """gas: 0 faint, 1 hidden, 2 full colour."""
        P = ti.static(self.state.P)
        v0 = self.view
        for i in range(self.pos.shape[0]):
            self.pos[i] = ti.Vector([-1.0, -1.0], ti.f32)
            self.rad[i] = ti.f32(0.0)
        for i in range(self.state.n_active[None]):
            x = P[i].x
            self.pos[i] = ti.cast(ti.Vector([(x[0] - v0[0]) / (v0[1] - v0[0]),
                                             (x[1] - v0[2]) / (v0[3] - v0[2])]), ti.f32)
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
            r = 0.6 * ti.sqrt(P[i].m / P[i].rho) / (v0[3] - v0[2])  # 1.2 x spacing / 2
            if liquid or gas != 1:
                self.rad[i] = ti.cast(r, ti.f32)

    def draw(self, canvas, field: str, clim: tuple[float, float], gas: str) -> None:
        self.fill(FIELD_NAMES.index(field), clim[0], clim[1], GAS.index(gas))
        canvas.set_background_color((1.0, 1.0, 1.0))
        canvas.circles(self.pos, radius=0.002, per_vertex_color=self.col,
                       per_vertex_radius=self.rad)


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
                    gas: str = "faint") -> np.ndarray:
    """One frame drawn by GGUI with no window (software Vulkan works): RGB uint8."""
    window = ti.ui.Window("taichi-drops", res, show_window=False)
    lv = LiveView(state, view)
    lv.draw(window.get_canvas(), field, clim, gas)
    img = to_rgb(window)
    window.destroy()
    return img


def run_live(cfg, name: str, res=(1280, 720), max_frames: int | None = None,
             show_window: bool = True, shots: Path = Path(".")) -> int:
    """The interactive loop (one analysis interval of simulated time per frame); returns the
    number of frames drawn."""
    window = ti.ui.Window(f"taichi-drops: {name}", res, vsync=True, show_window=show_window)
    canvas, gui = window.get_canvas(), window.get_gui()
    state = dict(field=0, gas=0, paused=False, shot=0, msg="")
    params = dict(we=cfg.we, x=cfg.x, delta=cfg.delta)

    def start(c):
        job = CollisionRun(c, name)
        return job, LiveView(job.sim.state, fitted_view(c.box, res))

    job, lv = start(cfg)
    frames = 0
    while window.running and (max_frames is None or frames < max_frames):
        restart = False
        for e in window.get_events(ti.ui.PRESS):
            if e.key == ti.ui.SPACE:
                state["paused"] = not state["paused"]
            elif e.key == "f":
                state["field"] = (state["field"] + 1) % len(FIELD_NAMES)
            elif e.key == "g":
                state["gas"] = (state["gas"] + 1) % len(GAS)
            elif e.key == "s":
                path = shots / f"{name}-{state['shot']:03d}.png"
                window.save_image(str(path))
                state["shot"] += 1
                state["msg"] = f"saved {path}"
            elif e.key == "r":
                restart = True
            elif e.key == ti.ui.ESCAPE:
                window.running = False
        with gui.sub_window("controls", 0.01, 0.01, 0.3, 0.3) as w:
            params["we"] = w.slider_float("We", params["we"], 1.0, 150.0)
            params["x"] = w.slider_float("x", params["x"], 0.0, 0.95)
            params["delta"] = w.slider_float("Delta", params["delta"], 0.25, 1.0)
            restart |= w.button("restart with these values")
            out = job.outcome.outcome if job.outcome else ""
            w.text(f"t = {job.sim.t:.2f} D/U   {out}")
            w.text(f"{FIELD_NAMES[state['field']]} ({FIELDS[FIELD_NAMES[state['field']]][0]}),"
                   f" gas {GAS[state['gas']]}   [space f g s r]")
            if state["msg"]:
                w.text(state["msg"])
        if restart:
            try:
                cfg = config_mod.make(cfg, **params)
                job, lv = start(cfg)
                state["msg"] = ""
            except ConfigError as e:
                state["msg"] = str(e)
        if not state["paused"] and job.sim.t < cfg.t_end:
            t_next = min(cfg.t_end, job.sim.t + cfg.analysis_interval)
            job.sim.advance(t_next)
            job.analyse()
            if lv.state is not job.sim.state:  # the pool grew: new fields
                lv = LiveView(job.sim.state, lv.extent)
        field = FIELD_NAMES[state["field"]]
        lv.draw(canvas, field, limits(cfg, field), GAS[state["gas"]])
        window.show()
        frames += 1
    window.destroy()
    return frames
