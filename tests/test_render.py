"""Offscreen frames, videos and strips: image assertions that can fail."""

from pathlib import Path

import imageio.v3 as iio
import matplotlib
import numpy as np
import pytest

from taichi_drops import render
from taichi_drops.io import Run

BOX = (4.0, 3.0)
DX = 0.05


def snapshot(t=0.0, shift=0.0):
    """Gas lattice with two liquid drops; the left drop slow (|u| 0.1), the right fast (0.9)."""
    g = np.stack(np.meshgrid(np.arange(0, BOX[0], DX) + DX / 2, np.arange(0, BOX[1], DX) + DX / 2,
                             indexing="ij"), -1).reshape(-1, 2)
    c1, c2 = np.array([1.2 + shift, 1.5]), np.array([2.8 - shift, 1.5])
    in1 = np.linalg.norm(g - c1, axis=1) < 0.5
    in2 = np.linalg.norm(g - c2, axis=1) < 0.5
    phase = (in1 | in2).astype(np.int32)
    u = np.zeros_like(g)
    u[in1, 0] = 0.1
    u[in2, 0] = -0.9
    rho = np.where(phase == 1, 1.0, 0.0012)
    p = np.where(in1, -0.5, np.where(in2, 0.5, 0.0))
    return dict(x=g, u=u, p=p, rho=rho, m=rho * DX * DX, phase=phase,
                tag=np.where(in1, 1, np.where(in2, 2, 0)).astype(np.int32), t=t)


def pixel(boxes, view, xy):
    c0, r0, c1, r1 = boxes[0]
    col = c0 + (xy[0] - view[0]) / (view[1] - view[0]) * (c1 - c0)
    row = r1 - (xy[1] - view[2]) / (view[3] - view[2]) * (r1 - r0)
    return round(row), round(col)


def lut_value(rgb, cmap="viridis"):
    """The colour-map position (0..1) whose colour is nearest to ``rgb``."""
    table = matplotlib.colormaps[cmap](np.linspace(0, 1, 256))[:, :3] * 255
    k = np.argmin(((table - np.asarray(rgb, float)) ** 2).sum(1))
    return k / 255, float(np.sqrt(((table[k] - rgb) ** 2).sum()))


def test_drops_are_where_the_drops_are_and_colour_follows_the_field():
    s = snapshot()
    view = (0.0, BOX[0], 0.0, BOX[1])
    boxes = []
    img = render.panels([s], ["velocity"], [(0.0, 1.0)], view, "test", (800, 500), "hide",
                        boxes=boxes)
    assert img.shape == (500, 800, 3) and img.dtype == np.uint8
    slow = img[pixel(boxes, view, (1.225, 1.525))]
    fast = img[pixel(boxes, view, (2.825, 1.525))]
    gas = img[pixel(boxes, view, (2.0, 0.3))]
    v_slow, e1 = lut_value(slow)
    v_fast, e2 = lut_value(fast)
    assert e1 < 12 and e2 < 12  # both drop centres carry colour-map colours
    assert v_slow == pytest.approx(0.1, abs=0.03) and v_fast == pytest.approx(0.9, abs=0.03)
    assert np.all(gas > 240)  # hidden gas: background


def test_pressure_colour_order_and_colour_bar():
    s = snapshot()
    view = (0.0, BOX[0], 0.0, BOX[1])
    boxes = []
    img = render.panels([s], ["pressure"], [(-1.0, 1.0)], view, "", (800, 500), "faint",
                        boxes=boxes)
    lo, _ = lut_value(img[pixel(boxes, view, (1.225, 1.525))], "coolwarm")
    hi, _ = lut_value(img[pixel(boxes, view, (2.825, 1.525))], "coolwarm")
    assert lo < 0.35 < 0.65 < hi  # p = -0.5 blue side, +0.5 red side
    # colour bar: right of the plot, a column running through the whole colour map
    c1 = int(boxes[0][2])
    right = img[:, c1 + 5:, :].reshape(-1, 3)
    vals = {round(lut_value(px, "coolwarm")[0], 1) for px in right[::7]
            if lut_value(px, "coolwarm")[1] < 6}
    assert {0.0, 0.5, 1.0} <= vals


def fake_run(n=6):
    snaps = [snapshot(t=0.1 * k, shift=0.05 * k) for k in range(n)]

    class R(Run):
        def snapshot(self, k):
            return snaps[k]

    return R(Path("x.h5"), dict(box=list(BOX), description="two drops"), "0",
             np.array([s["t"] for s in snaps]), {}, dict(preset="demo"))


@pytest.mark.parametrize("suffix", [".mp4", ".gif"])
def test_video_decodes_with_the_frame_count_and_size(tmp_path, suffix):
    out = render.render_run(fake_run(6), ["velocity", "pressure"], tmp_path / f"m{suffix}",
                            fps=5, size=(640, 360))
    frames = iio.imread(out, index=None)
    assert frames.shape[0] == 6 and frames.shape[1:3] == (360, 640)


def test_an_odd_mp4_size_is_padded_to_even(tmp_path):
    out = render.render_run(fake_run(3), ["velocity"], tmp_path / "odd.mp4", size=(641, 361))
    frames = iio.imread(out, index=None)
    assert frames.shape[0] == 3 and frames.shape[1:3] == (362, 642)
    assert not [p for p in tmp_path.iterdir() if p.name != "odd.mp4"]  # nothing left beside it


def test_strip_times_carry_units_and_a_scale_bar(tmp_path, monkeypatch):
    import matplotlib.axes

    titles, bars = [], []
    real_title, real_add = matplotlib.axes.Axes.set_title, matplotlib.axes.Axes.add_artist
    monkeypatch.setattr(matplotlib.axes.Axes, "set_title",
                        lambda ax, t, *a, **k: (titles.append(t), real_title(ax, t, *a, **k))[1])
    monkeypatch.setattr(matplotlib.axes.Axes, "add_artist",
                        lambda ax, a: (bars.append(a), real_add(ax, a))[1])
    render.render_run(fake_run(4), ["velocity"], tmp_path / "s.png", strip=2, size=(640, 300))
    assert titles == ["t = 0.00 D/U", "t = 0.30 D/U"]
    assert [b.txt_label.get_text() for b in bars if hasattr(b, "txt_label")] == ["1 D"]


def test_arrows_draw_the_liquid_velocity(tmp_path, monkeypatch):
    import matplotlib.axes

    got = []
    real = matplotlib.axes.Axes.quiver
    monkeypatch.setattr(matplotlib.axes.Axes, "quiver",
                        lambda ax, *a, **k: (got.append(a), real(ax, *a, **k))[1])
    plain = render.render_run(fake_run(3), ["velocity"], tmp_path / "a.png", strip=2)
    assert not got
    out = render.render_run(fake_run(3), ["velocity"], tmp_path / "b.png", strip=2, arrows=True)
    assert len(got) == 2 and all(0 < len(a[0]) <= 24 * 24 for a in got)
    assert not np.array_equal(iio.imread(plain), iio.imread(out))


def test_strips_in_vector_formats_and_at_a_higher_dpi(tmp_path):
    pdf = render.render_run(fake_run(4), ["velocity"], tmp_path / "s.pdf", strip=2)
    svg = render.render_run(fake_run(4), ["velocity"], tmp_path / "s.svg", strip=2)
    assert pdf.read_bytes().startswith(b"%PDF") and b"<svg" in svg.read_bytes()[:2000]
    lo = iio.imread(render.render_run(fake_run(4), ["velocity"], tmp_path / "a.png", strip=2,
                                      size=(640, 300)))
    hi = iio.imread(render.render_run(fake_run(4), ["velocity"], tmp_path / "b.png", strip=2,
                                      size=(640, 300), dpi=200))
    assert hi.shape[0] == pytest.approx(2 * lo.shape[0], abs=2)


def test_two_panels_fill_the_frame_and_long_titles_wrap():
    s = snapshot()
    view = render.liquid_view([s], BOX)
    boxes = []
    render.panels([s, s], ["velocity", "pressure"], [(0, 1), (-0.5, 0.5)], view,
                  "a long description " * 6, (960, 540), boxes=boxes)
    # stacked, each view widened to its cell: 38 % of the frame plotted (21 % side by side)
    assert sum((b[2] - b[0]) * (b[3] - b[1]) for b in boxes) / (960 * 540) > 0.33
    assert render.layout(2, 1.9, 16 / 9) == (2, 1) and render.layout(2, 1.0, 3.0) == (1, 2)
    assert render.widened((0, 2, 0, 1), 4.0) == (-1.0, 3.0, 0, 1)
    assert render.widened((0, 2, 0, 1), 1.0) == (0, 2, -0.5, 1.5)


def test_strip_holds_n_frames(tmp_path):
    out = render.render_run(fake_run(9), ["velocity"], tmp_path / "s.png", strip=3,
                            size=(640, 300))
    img = iio.imread(out)
    assert img.shape[0] == 300 and img.shape[1] % 3 == 0 and img.shape[1] >= 3 * 300


def test_run_limits_fixed_over_the_run():
    snaps = [snapshot(shift=0.05 * k) for k in range(3)]
    lo, hi = render.run_limits(snaps, "pressure")
    assert lo == -hi and hi == pytest.approx(0.5)
    assert render.run_limits(snaps, "velocity") == (0.0, pytest.approx(0.9))


def test_six_snapshots_of_one_field_wrap_into_two_rows_of_three(tmp_path):
    """The main job's picture: two rows of three panels (each row ``size[1]`` high), every
    panel titled with its time, one scale bar; two fields keep one row each."""
    one = iio.imread(render.render_run(fake_run(6), ["velocity"], tmp_path / "a.png", strip=6,
                                       size=(640, 200)))
    assert one.shape[0] == pytest.approx(400, abs=2)
    row = iio.imread(render.render_run(fake_run(6), ["velocity"], tmp_path / "b.png", strip=3,
                                       size=(640, 200)))
    assert row.shape[0] == pytest.approx(200, abs=2)
    assert one.shape[1] == pytest.approx(row.shape[1], rel=0.05)  # three columns in both
    two = iio.imread(render.render_run(fake_run(6), ["velocity", "pressure"], tmp_path / "c.png",
                                       strip=6, size=(640, 200)))
    assert two.shape[0] == pytest.approx(400, abs=2) and two.shape[1] > 1.8 * one.shape[1]
