"""The GGUI view: offscreen (software Vulkan) against the matplotlib renderer, and a real
window under xvfb that opens, steps and closes."""

import shutil
import subprocess
import sys

import numpy as np
import pytest
from test_render import BOX, lut_value, snapshot

from taichi_drops import live, render
from taichi_drops.state import ParticleState

needs_vulkan = pytest.mark.skipif(bool(live.why_not(show_window=False)),
                                  reason=live.why_not(show_window=False) or "ok")


def _state(s):
    n = len(s["x"])
    st = ParticleState(n + 8)
    st.load(dict(x=s["x"], u=s["u"], p=s["p"], m=s["m"], rho=s["rho"],
                 rho0=np.where(s["phase"] == 1, 1.0, 0.0012), h=np.full(n, 0.065),
                 phase=s["phase"], tag=s["tag"]))
    return st


@needs_vulkan
def test_ggui_offscreen_frame_matches_the_renderer():
    s = snapshot()
    res = (640, 480)
    view = live.fitted_view(BOX, res)
    gg = live.offscreen_frame(_state(s), view, "velocity", (0.0, 1.0), res, gas="hide")
    assert gg.shape == (480, 640, 3)
    boxes = []
    mp = render.panels([s], ["velocity"], [(0.0, 1.0)], view, "", (900, 600), "hide",
                       boxes=boxes)
    c0, r0, c1, r1 = (round(v) for v in boxes[0])
    crop = mp[r0:r1, c0:c1]
    rows = np.linspace(0, crop.shape[0] - 1, res[1]).round().astype(int)
    cols = np.linspace(0, crop.shape[1] - 1, res[0]).round().astype(int)
    crop = crop[rows][:, cols]
    a, b = gg.min(2) < 200, crop.min(2) < 200  # liquid pixels (gas hidden, white background)
    iou = (a & b).sum() / (a | b).sum()
    assert iou > 0.85, iou
    for xy, v in (((1.225, 1.525), 0.1), ((2.825, 1.525), 0.9)):  # drop colours agree
        col = round((xy[0] - view[0]) / (view[1] - view[0]) * (res[0] - 1))
        row = round((1 - (xy[1] - view[2]) / (view[3] - view[2])) * (res[1] - 1))
        got, err = lut_value(gg[row, col])
        assert err < 15 and got == pytest.approx(v, abs=0.03)


@pytest.mark.skipif(shutil.which("xvfb-run") is None or bool(live.why_not(False)),
                    reason="needs xvfb-run and Vulkan")
def test_window_under_xvfb_opens_steps_and_closes(tmp_path):
    p = subprocess.run(["xvfb-run", "-a", sys.executable, "-m", "taichi_drops", "--preset",
                        "stretching", "--resolution", "10", "--gui", "--max-steps", "3",
                        "--quiet", "--threads", "2"], capture_output=True, text=True,
                       timeout=300, cwd=tmp_path)
    assert p.returncode == 0, p.stderr[-2000:]
    assert "live window closed after 3 frames" in p.stdout


@pytest.mark.slow
def test_without_a_display_it_says_so_and_writes_a_video(tmp_path, monkeypatch, capsys):
    from taichi_drops import cli

    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    out = tmp_path / "o"
    rc = cli.main(["--preset", "stretching", "--resolution", "10", "--gui", "--max-steps", "3",
                   "--quiet", "--out", str(out), "--threads", "2"])
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 0 and any("no live window: no display" in e for e in err)
    assert (out / "video.mp4").is_file()


@needs_vulkan
def test_screenshot_saves_what_is_drawn(tmp_path):
    import imageio.v3 as iio
    import taichi as ti

    from taichi_drops import config

    s = snapshot()
    res = (640, 400)
    st = _state(s)
    cfg = config.make(case="collision", box=BOX)

    class Sim:  # what the window reads of a simulation
        state, t = st, 0.0

    window = ti.ui.Window("t", res, show_window=False)
    lw = live.LiveWindow(window, cfg, "shot", res, tmp_path, shown=False)
    lw.ui["save"] = True
    lw.frame(Sim())
    window.destroy()
    img = iio.imread(tmp_path / "shot-000.png")[..., :3]
    assert img.shape[:2] == (res[1], res[0]) and img.std() > 10  # not a blank image
    ref = live.offscreen_frame(st, live.fitted_view(BOX, res), "velocity", (0.0, 1.0), res)
    keep = np.ones(img.shape[:2], bool)
    keep[: int(0.35 * res[1]), : int(0.35 * res[0])] = False  # the controls panel
    a, b = (img.min(2) < 200) & keep, (ref.min(2) < 200) & keep
    assert (a & b).sum() / (a | b).sum() > 0.8


@needs_vulkan
@pytest.mark.parametrize("res", [(640, 480), (1280, 720)])
def test_particle_discs_leave_no_holes_inside_the_drops(res):
    s = snapshot()
    view = live.fitted_view(BOX, res)
    img = live.offscreen_frame(_state(s), view, "velocity", (0.0, 1.0), res, gas="hide")
    ys, xs = np.mgrid[0:res[1], 0:res[0]]
    px = view[0] + (xs + 0.5) / res[0] * (view[1] - view[0])
    py = view[3] - (ys + 0.5) / res[1] * (view[3] - view[2])
    liq = s["phase"] == 1
    for tag in (1, 2):
        c = s["x"][liq & (s["tag"] == tag)].mean(0)
        inside = (px - c[0]) ** 2 + (py - c[1]) ** 2 < 0.3**2  # well inside the drop
        assert (img[inside].min(1) > 240).mean() < 0.005  # white: a hole between discs


@pytest.mark.slow  # three collision runs, two compiles
def test_a_restart_with_new_inputs_reuses_the_kernels_and_matches_a_fresh_run():
    """The live window's restart: a run of new We, x, Delta in the old pool (same solver, so no
    compile) takes the same steps as a run built from scratch."""
    from taichi_drops import config
    from taichi_drops.collision import CollisionRun

    base = dict(resolution=10, box=(4.0, 3.0), t_end=0.05)
    first = CollisionRun(config.make(we=20.0, x=0.0, delta=1.0, **base), "live")
    first.run()
    solver = first.sim.solver
    new = config.make(we=40.0, x=0.4, delta=0.8, **base)
    again = CollisionRun(new, "live", reuse=first.sim)
    assert again.sim.solver is solver and again.sim.t == 0.0
    again.run()
    fresh = CollisionRun(new, "live")
    fresh.run()
    a, b = again.sim.snapshot(), fresh.sim.snapshot()
    assert again.sim.step == fresh.sim.step > 0
    ia, ib = np.argsort(a["pid"]), np.argsort(b["pid"])
    np.testing.assert_array_equal(a["phase"][ia], b["phase"][ib])
    for k in ("x", "u", "rho", "p"):  # the same to round-off (threaded sums: 1e-16 a step)
        np.testing.assert_allclose(a[k][ia], b[k][ib], rtol=0, atol=1e-11, err_msg=k)
    assert again.summary()["inputs"]["we"] == 40.0
    # another layout (a different resolution) cannot reuse the pool: refused, nothing changed
    before = again.sim.snapshot()
    assert not again.sim.reset(config.make(we=40.0, x=0.4, delta=0.8,
                                           **{**base, "resolution": 12}))
    assert again.sim.t > 0 and np.array_equal(again.sim.snapshot()["x"], before["x"])


@needs_vulkan
def test_velocity_arrows_are_drawn_where_the_liquid_moves():
    """Key 'a': a black segment from one liquid particle in 7, 0.3 D long per U. The right drop
    moves at 0.9 U (arrows 0.27 D), the left at 0.1 U (0.03 D); without arrows nothing is black
    (the darkest viridis colour is (68, 1, 84))."""
    s = snapshot()
    res = (640, 480)
    st = _state(s)
    view = live.fitted_view(BOX, res)
    plain = live.offscreen_frame(st, view, "velocity", (0.0, 1.0), res, gas="hide")
    arrows = live.offscreen_frame(st, view, "velocity", (0.0, 1.0), res, gas="hide",
                                  arrows=True)
    black = lambda img: img.max(2) < 40  # noqa: E731
    assert not black(plain).any()
    b = black(arrows)
    mid = round((2.0 - view[0]) / (view[1] - view[0]) * res[0])  # between the drops
    left, right = b[:, :mid].sum(), b[:, mid:].sum()
    assert right > 200 and right > 3 * left, (left, right)
