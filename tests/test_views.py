"""3D views, overlays and animations (auvtrack.plotting.views, `auvtrack plot --3d/--overlay`,
`auvtrack animate`)."""

from __future__ import annotations

import shutil

import numpy as np
import pytest

pytest.importorskip("matplotlib")

from auvtrack.cli import main  # noqa: E402
from auvtrack.errors import ConfigError  # noqa: E402
from auvtrack.geometry import euler_zyx_to_matrix  # noqa: E402
from auvtrack.plotting import views  # noqa: E402
from auvtrack.plotting.views import animate, overlay_figure, path_3d_figure  # noqa: E402
from auvtrack.sim.result import SimulationResult  # noqa: E402


def _synthetic(n=41, descend=4.0, east=0.0, yaw_rate=0.5):
    """A result moving north and descending ``descend`` metres, yawing; the reference
    is 0.3 m to the east."""
    t = np.linspace(0.0, 4.0, n)
    p = np.stack([t, east + 0.2 * np.sin(t), descend * t / t[-1]], axis=1)
    R = np.stack([euler_zyx_to_matrix([0.0, 0.0, yaw_rate * s]) for s in t])
    ref = p + np.array([0.0, 0.3, 0.0])
    return SimulationResult(t, {"p_n": p, "R_nb": R, "ref_p_n": ref, "ref_R_nr": R, "x": p - ref,
                                "Q": np.broadcast_to(np.eye(3), (n, 3, 3))},
                            metadata={"vehicle": "synthetic", "trajectory": "test"})


@pytest.fixture(scope="module")
def results_files(tmp_path_factory):
    d = tmp_path_factory.mktemp("views")
    a, b = d / "a.nc", d / "b.nc"
    _synthetic().save(a)
    _synthetic(descend=2.0, east=1.0).save(b)
    return a, b


def _screen_y(ax, pts_n):
    """Display y (pixels, up) of NED points as drawn in the 3D axes."""
    from mpl_toolkits.mplot3d import proj3d

    p = np.asarray(pts_n, dtype=float)
    x2, y2, _ = proj3d.proj_transform(p[:, 1], p[:, 0], p[:, 2], ax.get_proj())
    return ax.transData.transform(np.column_stack([x2, y2]))[:, 1]


def test_path_3d_figure_has_path_reference_and_frame_arrows():
    import matplotlib.pyplot as plt

    res = _synthetic(n=41)
    fig = path_3d_figure(res, frames_every=10)
    fig.canvas.draw()
    (ax,) = fig.axes
    lines = {ln.get_gid(): ln for ln in ax.get_lines()}
    assert set(lines) == {"path", "reference"}
    assert lines["reference"].get_linestyle() == "--"
    assert lines["path"].get_linestyle() == "-"
    quivers = {c.get_gid(): c for c in ax.collections if (c.get_gid() or "").startswith("body_")}
    assert set(quivers) == {"body_x", "body_y", "body_z"}
    for gid, col in zip(("body_x", "body_y", "body_z"), views.FRAME_COLOURS):
        q = quivers[gid]
        assert len(q.get_segments()) == 3 * 5  # samples 0, 10, 20, 30, 40; shaft + two head strokes each
        np.testing.assert_allclose(q.get_color()[0], __import__("matplotlib").colors.to_rgba(col))
    plt.close(fig)


def test_default_frame_count_and_arrow_direction_follow_R_nb():
    import matplotlib.pyplot as plt

    res = _synthetic(n=100, yaw_rate=0.0)  # heading north: body x = North, y = East, z = Down
    fig = path_3d_figure(res, n_frames=10)
    fig.canvas.draw()
    ax = fig.axes[0]
    qx = next(c for c in ax.collections if c.get_gid() == "body_x")
    assert len(qx.get_segments()) == 3 * 10
    seg = np.asarray(qx._segments3d)[0]  # the first shaft [head, tail], plot coordinates (East, North, Down)
    d = seg[0] - seg[1]
    assert d[1] > 0 and abs(d[0]) < 1e-9 and abs(d[2]) < 1e-9  # forward = North
    qz = next(c for c in ax.collections if c.get_gid() == "body_z")
    dz = -np.diff(np.asarray(qz._segments3d)[0], axis=0)[0]
    assert dz[2] > 0  # body z along +Down
    plt.close(fig)


def test_a_descending_vehicle_goes_down_in_the_picture():
    import matplotlib.pyplot as plt

    res = _synthetic(descend=4.0)
    fig = path_3d_figure(res)
    fig.canvas.draw()
    ax = fig.axes[0]
    assert ax.zaxis_inverted()
    y_start, y_end = _screen_y(ax, res.p_n[[0, -1]])
    assert y_end < y_start - 50  # pixels: lower on the screen
    # a point straight below (larger D) is drawn lower, whatever the horizontal position
    y_top, y_deep = _screen_y(ax, [[0.0, 0.0, 0.0], [0.0, 0.0, 3.0]])
    assert y_deep < y_top
    assert "Down" in ax.get_zlabel()
    plt.close(fig)


def test_equal_aspect_cube_and_degenerate_path():
    import matplotlib.pyplot as plt

    res = _synthetic()
    fig = path_3d_figure(res)
    ax = fig.axes[0]
    spans = [abs(np.diff(lim)[0]) for lim in (ax.get_xlim(), ax.get_ylim(), ax.get_zlim())]
    np.testing.assert_allclose(spans, spans[0])
    plt.close(fig)
    n = 5  # station keeping at one point: a finite view, no error
    still = SimulationResult(np.arange(n) * 0.1, {"p_n": np.zeros((n, 3)), "R_nb": np.broadcast_to(np.eye(3), (n, 3, 3)),
                                                  "ref_p_n": np.zeros((n, 3))})
    fig = path_3d_figure(still)
    assert np.all(np.isfinite(fig.axes[0].get_xlim()))
    plt.close(fig)


def test_diverged_values_are_gaps_not_errors():
    import matplotlib.pyplot as plt

    res = _synthetic()
    p = np.array(res.p_n)
    p[-5:] = np.inf
    fig = path_3d_figure(res.replace(p_n=p, status="diverged"), frames_every=5)
    fig.canvas.draw()
    assert np.all(np.isfinite(fig.axes[0].get_xlim()))
    plt.close(fig)


def test_frames_every_must_be_positive():
    with pytest.raises(ConfigError, match="frames_every"):
        path_3d_figure(_synthetic(), frames_every=0)


def test_overlay_of_two_results():
    import matplotlib.pyplot as plt

    a, b = _synthetic(), _synthetic(descend=2.0, east=1.0)
    fig = overlay_figure({"a": a, "b": b}, title="two")
    ax3 = next(ax for ax in fig.axes if ax.name == "3d")
    gids = sorted(ln.get_gid() for ln in ax3.get_lines())
    assert gids == ["path:a", "path:b", "reference:a", "reference:b"]
    time_axes = [ax for ax in fig.axes if ax.name != "3d"]
    assert len(time_axes) == 2 and all(len(ax.get_lines()) == 2 for ax in time_axes)
    plt.close(fig)
    fig = overlay_figure({"a": a, "a again": a})  # a shared reference is drawn once, grey
    ax3 = next(ax for ax in fig.axes if ax.name == "3d")
    refs = [ln for ln in ax3.get_lines() if ln.get_gid().startswith("reference")]
    assert len(refs) == 1 and refs[0].get_label() == "reference"
    plt.close(fig)
    with pytest.raises(ConfigError):
        overlay_figure({})


def _gif_frames(path):
    from PIL import Image

    with Image.open(path) as im:
        assert im.format == "GIF"
        return im.n_frames


def test_animate_writes_a_gif_with_the_expected_frames(tmp_path):
    res = _synthetic(n=41)
    calls = []
    out = animate(res, tmp_path / "run.gif", fps=10, every=5, progress=lambda d, n: calls.append((d, n)))
    assert out == tmp_path / "run.gif"
    assert _gif_frames(out) == 9  # samples 0, 5, ..., 40
    assert calls[-1] == (9, 9) and len(calls) == 9
    assert sorted(p.name for p in tmp_path.iterdir()) == ["run.gif"]
    # default stride: real time at fps (t step 0.1 s, 10 fps -> every sample), capped at max_frames
    out = animate(res, tmp_path / "capped.gif", fps=10, max_frames=8, progress=False)
    assert _gif_frames(out) <= 9  # stride ceil(41 / 8) = 6: 0, 6, ..., 36 and the last sample


def test_gif_frames_kept_in_palette_mode_give_the_same_file(tmp_path, monkeypatch):
    """The GIF writer keeps each frame as the encoder's palette image (a third of the memory
    of RGB frames); the file is byte for byte matplotlib's PillowWriter's."""
    from matplotlib import animation

    res = _synthetic(n=21)
    held = []
    real = views._writer

    def watching(fmt, fps):
        w = real(fmt, fps)
        held.append(w)
        return w

    monkeypatch.setattr(views, "_writer", watching)
    ours = animate(res, tmp_path / "ours.gif", fps=10, every=4, progress=False)
    assert {im.mode for im in held[0]._frames} == {"P"}

    class Plain(animation.PillowWriter):  # matplotlib's own frames (RGB), the same finish
        def finish(self):
            self._frames[0].save(self.outfile, format="GIF", save_all=True, append_images=self._frames[1:],
                                 duration=int(1000 / self.fps), loop=0)

    monkeypatch.setattr(views, "_writer", lambda fmt, fps: Plain(fps=fps))
    plain = animate(res, tmp_path / "plain.gif", fps=10, every=4, progress=False)
    assert ours.read_bytes() == plain.read_bytes()


@pytest.mark.parametrize("exc", [RuntimeError("disk on fire"), KeyboardInterrupt()])
def test_animate_interrupted_leaves_no_temporary_file(tmp_path, exc):
    target = tmp_path / "run.gif"
    target.write_bytes(b"old")

    def boom(done, total):
        if done == 3:
            raise exc

    with pytest.raises(type(exc) if isinstance(exc, KeyboardInterrupt) else Exception):
        animate(_synthetic(), target, fps=10, every=2, progress=boom)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["run.gif"]
    assert target.read_bytes() == b"old"


def test_animate_stops_at_a_noted_signal_whose_exception_was_swallowed(tmp_path):
    """A SIGTERM whose Terminated a library swallowed during start-up had let animate render
    every frame (over 30 s) before the CLI reported it (eighth fuzz run): each frame is a
    safe point (io.atomic.check_interrupted)."""
    import signal

    from auvtrack.io.atomic import SIGNALS, Terminated

    target = tmp_path / "run.gif"
    drawn = []
    SIGNALS.reset()
    try:
        def noted(done, total):
            drawn.append(done)
            if done == 2:
                SIGNALS.note(signal.SIGTERM)  # noted, its exception lost

        with pytest.raises(Terminated):
            animate(_synthetic(), target, fps=10, every=2, progress=noted)
    finally:
        SIGNALS.reset()
    assert drawn == [1, 2] and list(tmp_path.iterdir()) == []


def test_animate_rejects_bad_formats_and_options(tmp_path, monkeypatch):
    res = _synthetic()
    with pytest.raises(ConfigError, match=r"\.gif or \.mp4"):
        animate(res, tmp_path / "x.avi")
    with pytest.raises(ConfigError, match="fps"):
        animate(res, tmp_path / "x.gif", fps=0)
    with pytest.raises(ConfigError, match="every"):
        animate(res, tmp_path / "x.gif", every=0)
    monkeypatch.setattr(views.shutil, "which", lambda name: None)
    with pytest.raises(ConfigError, match="ffmpeg"):
        animate(res, tmp_path / "x.mp4")
    assert views.default_animation_suffix() == ".gif"
    assert list(tmp_path.iterdir()) == []


@pytest.mark.skipif(shutil.which("ffmpeg") is None, reason="ffmpeg not installed")
def test_animate_writes_mp4_with_ffmpeg(tmp_path):
    out = animate(_synthetic(), tmp_path / "run.mp4", fps=10, every=4, progress=False)
    data = out.read_bytes()
    assert data[4:8] == b"ftyp"  # an MP4 container
    assert sorted(p.name for p in tmp_path.iterdir()) == ["run.mp4"]


# -- CLI -----------------------------------------------------------------------------

def test_cli_plot_3d_and_overlay(results_files, tmp_path, capsys):
    a, b = results_files
    assert main(["plot", str(a), "--3d", "-o", str(tmp_path / "a3d.png")]) == 0
    assert (tmp_path / "a3d.png").stat().st_size > 10_000
    assert main(["plot", str(a), str(b), "--overlay", "-o", str(tmp_path / "ov.png")]) == 0
    assert (tmp_path / "ov.png").stat().st_size > 10_000
    out = capsys.readouterr().out
    assert "a3d.png" in out and "ov.png" in out


def test_cli_views_read_only_what_they_draw_decimated(results_files, tmp_path, monkeypatch):
    from auvtrack.plotting.figures import MAX_POINTS
    from auvtrack.plotting.views import VIEW_VARIABLES
    from auvtrack.sim.result import SimulationResult

    a, b = results_files
    loaded = []
    real_load = SimulationResult.load.__func__
    monkeypatch.setattr(SimulationResult, "load", classmethod(lambda cls, p, **k: loaded.append(k) or
                                                              real_load(cls, p, **k)))
    assert main(["plot", str(a), str(b), "--overlay", "-o", str(tmp_path / "ov.png")]) == 0
    assert main(["plot", str(a), "--3d", "-o", str(tmp_path / "a3d.png")]) == 0
    assert loaded == [{"variables": VIEW_VARIABLES, "max_points": MAX_POINTS}] * 3
    loaded.clear()
    assert main(["animate", str(a), "-o", str(tmp_path / "a.gif"), "-q", "--every", "20"]) == 0
    assert loaded == [{"variables": VIEW_VARIABLES}]  # every sample: --every counts the file's samples
    full = real_load(SimulationResult, a)
    part = real_load(SimulationResult, a, variables=VIEW_VARIABLES)
    np.testing.assert_array_equal(part.p_n, full.p_n)
    assert np.isnan(part.force_b).all() and part.force_b.strides == (0, 0)  # not read: NaN, no memory
    assert not part.force_b.flags.writeable


def test_cli_plot_3d_default_name_keeps_the_tracking_figure(results_files, tmp_path):
    a, _ = results_files
    local = tmp_path / "a.nc"
    shutil.copy(a, local)
    assert main(["plot", str(local), "--3d"]) == 0
    assert (tmp_path / "a_3d.png").is_file() and not (tmp_path / "a.png").exists()
    assert main(["plot", str(local)]) == 0  # single input, no option: unchanged behaviour
    assert (tmp_path / "a.png").is_file()


@pytest.mark.parametrize("argv, code, msg", [
    (["plot", "{a}", "{b}"], 2, "--overlay"),
    (["plot", "{a}", "--3d", "-o", "{a}"], 2, "results file being read"),
    (["plot", "{a}", "{b}", "--overlay", "-o", "{b}"], 2, "results file being read"),
    (["plot", "{a}", "--3d", "-o", "{tmp}/fig.xyz"], 2, ".png"),
    (["plot", "{tmp}/missing.nc", "--3d"], 4, "does not exist"),
    (["plot", "{a}", "{tmp}/missing.nc", "--overlay", "-o", "{tmp}/o.png"], 4, "does not exist"),
    (["plot", "{a}", "--3d", "-o", "{tmp}/nodir/fig.png"], 4, "does not exist"),
    (["animate", "{a}", "-o", "{tmp}/x.avi"], 2, ".gif"),
    (["animate", "{a}", "--fps", "0", "-o", "{tmp}/x.gif"], 2, "--fps"),
    (["animate", "{a}", "--every", "0", "-o", "{tmp}/x.gif"], 2, "--every"),
    (["animate", "{a}", "-o", "{a}"], 2, "results file being read"),
    (["animate", "{tmp}/missing.nc"], 4, "does not exist"),
    (["animate", "{a}", "-o", "{tmp}/nodir/x.gif"], 4, "does not exist"),
])
def test_cli_errors_and_exit_codes(results_files, tmp_path, capsys, argv, code, msg):
    a, b = results_files
    argv = [s.format(a=a, b=b, tmp=tmp_path) for s in argv]
    assert main(argv) == code
    assert msg in capsys.readouterr().err
    assert [p for p in tmp_path.iterdir() if p.is_file()] == []  # nothing written before the check failed


def test_cli_animate_mp4_without_ffmpeg_is_a_usage_error(results_files, tmp_path, monkeypatch, capsys):
    a, _ = results_files
    monkeypatch.setattr(views.shutil, "which", lambda name: None)
    assert main(["animate", str(a), "-o", str(tmp_path / "x.mp4")]) == 2
    assert "ffmpeg" in capsys.readouterr().err
    assert list(tmp_path.iterdir()) == []


def test_cli_animate_writes_the_default_gif(results_files, tmp_path, monkeypatch, capsys):
    a, _ = results_files
    local = tmp_path / "a.nc"
    shutil.copy(a, local)
    monkeypatch.setattr(views.shutil, "which", lambda name: None)  # no ffmpeg: GIF
    assert main(["animate", str(local), "--every", "8", "--fps", "5", "-q"]) == 0
    assert _gif_frames(tmp_path / "a.gif") == 6  # 0, 8, ..., 40
    assert "a.gif" in capsys.readouterr().out
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.gif", "a.nc"]


def test_cli_animate_interrupted_exits_130_and_leaves_nothing(results_files, tmp_path, monkeypatch):
    a, _ = results_files
    real = views._writer

    class Boom:
        def __init__(self, w):
            self.w, self.n = w, 0

        def saving(self, *args, **kw):
            return self.w.saving(*args, **kw)

        def grab_frame(self, **kw):
            self.n += 1
            if self.n == 2:
                raise KeyboardInterrupt
            self.w.grab_frame(**kw)

    monkeypatch.setattr(views, "_writer", lambda fmt, fps: Boom(real(fmt, fps)))
    assert main(["animate", str(a), "-o", str(tmp_path / "x.gif"), "--every", "4", "-q"]) == 130
    assert list(tmp_path.iterdir()) == []
