"""3D views of results: the path with body frames, overlays of several runs, animations.

The world frame is NED (z down). The 3D axes show East to the right, North into the
picture and Down *downwards*: the vertical axis is the down coordinate ``D`` of
``p_n`` with the axis inverted, so a vehicle that descends (``D`` grows) goes down in the
picture and the view is a proper (right-handed, unmirrored) picture of the water column.
Body axes (FRD) are drawn as short arrows: x (forward) red, y (right) green, z (down)
blue. The reference is dashed.

matplotlib is imported only when a view is made (see :mod:`auvtrack.plotting.figures`).
"""

from __future__ import annotations

import os
import shutil
import tempfile
from pathlib import Path
from typing import Callable, Mapping

import numpy as np

from ..errors import ArgumentTypeError, ConfigError, ResultFileError, describe
from .checks import MAX_DPI, MAX_FPS, check_dpi, check_result, check_results, check_title, positive_int  # noqa: F401
from .figures import _finite, _pyplot

__all__ = ["path_3d_figure", "overlay_figure", "VIEW_VARIABLES", "animate", "animation_formats", "default_animation_suffix",
           "FRAME_COLOURS"]

#: colours of the body axes x (forward), y (right), z (down)
FRAME_COLOURS = ("tab:red", "tab:green", "tab:blue")

_NED_TO_PLOT = (1, 0, 2)  # plot axes (x, y, z) = (East, North, Down)



#: the result variables :func:`path_3d_figure`, :func:`overlay_figure` and :func:`animate`
#: draw: ``auvtrack plot --3d / --overlay`` read only these from a results file, decimated to
#: :data:`~auvtrack.plotting.figures.MAX_POINTS` samples, and ``auvtrack animate`` only these
#: (every sample), so a long run's view does not load the run
VIEW_VARIABLES = ("p_n", "R_nb", "ref_p_n", "attitude_error", "x")  # x: the position error |x|


def _plot_xyz(p_n):
    """NED points (n, 3) as the plot's (East, North, Down) columns."""
    p = _finite(p_n)
    return p[:, 1], p[:, 0], p[:, 2]


def _setup_3d(ax, points, min_span: float = 1.0) -> float:
    """Cube limits around the finite ``points`` (n, 3 NED), equal aspect, Down axis
    inverted and labelled. Returns the cube's side [m]."""
    pts = _finite(np.asarray(points, dtype=float).reshape(-1, 3))
    pts = pts[np.all(np.isfinite(pts), axis=1)]
    if len(pts):
        lo, hi = pts.min(axis=0), pts.max(axis=0)
    else:
        lo = hi = np.zeros(3)
    centre = (lo + hi) / 2
    side = max(float(np.max(hi - lo)) * 1.08, min_span)
    n, e, d = centre
    h = side / 2
    ax.set_xlim(e - h, e + h)
    ax.set_ylim(n - h, n + h)
    ax.set_zlim(d - h, d + h)
    ax.invert_zaxis()  # NED: down is down in the picture
    ax.set_box_aspect((1, 1, 1))
    ax.set_xlabel("East [m]")
    ax.set_ylabel("North [m]")
    ax.set_zlabel("Down [m] (axis points down)")
    return side


def _mark_start(ax, p_n, colour) -> None:
    """A cross at the first finite point of a reference (a station-keeping reference is
    a single point, invisible as a line)."""
    p = _finite(p_n)
    good = np.nonzero(np.all(np.isfinite(p), axis=1))[0]
    if len(good):
        s = p[good[0]]
        ax.scatter([s[1]], [s[0]], [s[2]], color=colour, marker="x", s=30, depthshade=False)


def _frame_indices(n: int, frames_every: int | None, n_frames: int) -> np.ndarray:
    if n == 0:
        return np.zeros(0, dtype=int)
    if frames_every is None:
        frames_every = max(1, int(np.ceil(n / max(n_frames, 1))))
    if int(frames_every) < 1:
        raise ConfigError(f"frames_every: expected a positive integer, got {frames_every}")
    return np.arange(0, n, min(int(frames_every), n))  # a stride beyond n (10**400) is one frame, no overflow


def _draw_frames(ax, p_n, R_nb, idx, length: float, gid: str = "body") -> list:
    """Body axes at samples ``idx`` as three quiver collections (x red, y green, z blue);
    samples with non-finite values are skipped."""
    p = _finite(np.asarray(p_n, dtype=float)[idx])
    R = np.asarray(R_nb, dtype=float)[idx]
    ok = np.all(np.isfinite(p), axis=1) & np.all(np.isfinite(R), axis=(1, 2))
    p, R = p[ok], R[ok]
    out = []
    for k, (col, lab) in enumerate(zip(FRAME_COLOURS, "xyz")):
        axis_n = R[:, :, k]  # column k of R_nb: body axis k in NED
        q = ax.quiver(p[:, 1], p[:, 0], p[:, 2], axis_n[:, 1], axis_n[:, 0], axis_n[:, 2],
                      length=length, arrow_length_ratio=0.25, color=col, linewidth=1.2,
                      label=f"body {lab} ({'forward' if k == 0 else 'right' if k == 1 else 'down'})")
        q.set_gid(f"{gid}_{lab}")
        out.append(q)
    return out


def path_3d_figure(result, frames_every: int | None = None, *, n_frames: int = 15, title: str | None = None,
                   frame_length: float | None = None):
    """The vehicle's path against the reference in 3D, with body frames along it.

    Parameters
    ----------
    result : SimulationResult
        The run to draw (``p_n``, ``R_nb``, ``ref_p_n``).
    frames_every : int, optional
        Draw the body frame every this many samples (default: about ``n_frames`` frames).
    n_frames : int
        Number of frames drawn when ``frames_every`` is not given.
    title : str, optional
        Figure title (default: vehicle, trajectory and status).
    frame_length : float, optional
        Length of the body-axis arrows [m] (default: 7 % of the view).

    Returns
    -------
    matplotlib.figure.Figure
        One 3D axes: East, North and Down (inverted: down is down), equal aspect. The
        vehicle path is a solid line (gid ``"path"``), the reference dashed (gid
        ``"reference"``), the body axes three quiver collections (gids ``"body_x"``,
        ``"body_y"``, ``"body_z"``; red, green, blue).
    """
    from ..validation import as_float

    check_result("result", result)
    positive_int("frames_every", frames_every, optional=True)
    positive_int("n_frames", n_frames)
    check_title(title)
    if frame_length is not None:
        as_float("frame_length", frame_length, positive=True)
    plt = _pyplot()
    fig = plt.figure(figsize=(8, 7), constrained_layout=True)
    ax = fig.add_subplot(projection="3d")
    side = _setup_3d(ax, np.concatenate([np.asarray(result.p_n), np.asarray(result.ref_p_n)]))
    (ref,) = ax.plot(*_plot_xyz(result.ref_p_n), color="tab:orange", ls="--", lw=1.4, label="reference")
    ref.set_gid("reference")
    _mark_start(ax, result.ref_p_n, "tab:orange")
    (path,) = ax.plot(*_plot_xyz(result.p_n), color="k", lw=1.5, label="vehicle")
    path.set_gid("path")
    p = _finite(result.p_n)
    good = np.nonzero(np.all(np.isfinite(p), axis=1))[0]
    if len(good):
        s, e = p[good[0]], p[good[-1]]
        ax.scatter([s[1]], [s[0]], [s[2]], color="k", marker="o", s=25, label="start", depthshade=False)
        ax.scatter([e[1]], [e[0]], [e[2]], color="k", marker="s", s=25, label="end", depthshade=False)
    idx = _frame_indices(len(result.t), frames_every, n_frames)
    _draw_frames(ax, result.p_n, result.R_nb, idx, frame_length or 0.07 * side)
    ax.legend(loc="upper left", fontsize=8)
    info = result.info
    fig.suptitle(title or f"{info.vehicle}: {info.trajectory} [{result.status}] - NED, body frames FRD",
                 fontsize=10)
    return fig


def overlay_figure(results: Mapping[str, object], title: str | None = None, frames_every: int | None = None):
    """Several runs in one figure: their 3D paths (left) and position and attitude errors
    over time (right).

    Parameters
    ----------
    results : mapping of str to SimulationResult
        Label -> run; each run has its own colour.
    title : str, optional
        Figure title.
    frames_every : int, optional
        Also draw body frames every this many samples (default: none).

    Returns
    -------
    matplotlib.figure.Figure
        A 3D axes (paths solid, references dashed in the run's colour; a reference equal
        to an earlier one is drawn once, grey when all runs share it) and two time axes: ``|x|`` [m] (log) and the
        attitude error [deg].
    """
    if isinstance(results, Mapping) and not results:
        raise ConfigError("overlay_figure: expected at least one result")
    check_results("results", results)
    check_title(title)
    positive_int("frames_every", frames_every, optional=True)
    plt = _pyplot()
    fig = plt.figure(figsize=(14, 7), constrained_layout=True)
    gs = fig.add_gridspec(2, 2, width_ratios=(1.15, 1.0))
    ax3 = fig.add_subplot(gs[:, 0], projection="3d")
    ax_p = fig.add_subplot(gs[0, 1])
    ax_a = fig.add_subplot(gs[1, 1], sharex=ax_p)
    pts = np.concatenate([np.concatenate([np.asarray(r.p_n), np.asarray(r.ref_p_n)]) for r in results.values()])
    side = _setup_3d(ax3, pts)
    refs: list[tuple[np.ndarray, object, list[str]]] = []  # (reference, its line, labels of runs sharing it)
    for i, (label, res) in enumerate(results.items()):
        col = f"C{i % 10}"
        ref = np.asarray(res.ref_p_n)
        same = [r for r in refs if r[0].shape == ref.shape and np.allclose(r[0], ref, equal_nan=True)]
        if same:
            same[0][2].append(label)
        else:
            (line,) = ax3.plot(*_plot_xyz(ref), color=col, ls="--", lw=1, alpha=0.8)
            line.set_gid(f"reference:{label}")
            _mark_start(ax3, ref, col)
            refs.append((ref, line, [label]))
        (line,) = ax3.plot(*_plot_xyz(res.p_n), color=col, lw=1.6, label=label)
        line.set_gid(f"path:{label}")
        if frames_every:
            _draw_frames(ax3, res.p_n, res.R_nb, _frame_indices(len(res.t), frames_every, 0), 0.07 * side,
                         gid=f"body:{label}")
        ax_p.semilogy(res.t, np.maximum(_finite(res.position_error), 1e-9), color=col, label=label)
        ax_a.plot(res.t, _finite(np.degrees(res.attitude_error)), color=col, label=label)
    for _, line, labels in refs:
        if len(refs) == 1 and len(labels) > 1:  # one reference for all runs
            line.set_color("0.3")
            line.set_label("reference")
        else:
            line.set_label(f"reference ({', '.join(labels)})")
    ax3.legend(loc="upper left", fontsize=8)
    ax3.set_title("Paths (solid) and references (dashed)", fontsize=10)
    ax_p.set(ylabel="position error |x| [m]", title="Position error")
    ax_a.set(xlabel="t [s]", ylabel="attitude error [deg]", title="Attitude error (rotation angle of Q)")
    ax_p.legend(fontsize=8)
    ax_a.legend(fontsize=8)
    if title:
        fig.suptitle(title)
    return fig


# -- animation ------------------------------------------------------------------------

def _ffmpeg_available() -> bool:
    if shutil.which("ffmpeg") is None:
        return False
    from matplotlib import animation

    return animation.writers.is_available("ffmpeg")


def animation_formats() -> dict[str, str]:
    """Animation file suffixes this machine can write: ``gif`` always (Pillow), ``mp4``
    when ffmpeg is on the PATH and matplotlib finds it."""
    out = {"gif": "GIF (Pillow)"}
    if _ffmpeg_available():
        out["mp4"] = "MP4 H.264 (ffmpeg)"
    return out


def default_animation_suffix() -> str:
    """``".mp4"`` where ffmpeg is present, else ``".gif"``."""
    return ".mp4" if "mp4" in animation_formats() else ".gif"


def _writer(fmt: str, fps: int):
    from matplotlib import animation

    if fmt == "mp4":
        # the temporary file's name does not end in .mp4: name the container
        return animation.FFMpegWriter(fps=fps, codec="libx264", extra_args=["-pix_fmt", "yuv420p", "-f", "mp4"])

    class _GifWriter(animation.PillowWriter):
        """PillowWriter that names the format (the temporary file ends in .part) and keeps
        each opaque frame in palette mode, as the GIF encoder would convert it
        (``convert("P", palette=ADAPTIVE)``): the same file, a third of the memory of the
        RGB frames held until the end."""

        def grab_frame(self, **savefig_kwargs):
            from PIL import Image

            super().grab_frame(**savefig_kwargs)
            if self._frames[-1].mode == "RGB":
                self._frames[-1] = self._frames[-1].convert("P", palette=Image.Palette.ADAPTIVE)

        def finish(self):
            if not self._frames:  # stopped before the first frame (saving()'s finally): nothing to write
                return
            self._frames[0].save(self.outfile, format="GIF", save_all=True, append_images=self._frames[1:],
                                 duration=int(1000 / self.fps), loop=0)

    return _GifWriter(fps=fps)


def _frame_stride(t: np.ndarray, fps: int, max_frames: int) -> int:
    n = len(t)
    if n < 2:
        return 1
    dt = float(np.median(np.diff(t)))
    real_time = max(1, int(round(1.0 / (fps * dt)))) if dt > 0 else 1
    return max(real_time, int(np.ceil(n / max_frames)))


def animate(result, path: str | os.PathLike, fps: int = 20, *, every: int | None = None, max_frames: int = 200,
            progress: bool | Callable[[int, int], None] | None = True, title: str | None = None,
            dpi: int = 80) -> Path:
    """Write an animation of a run: the vehicle's body frame moving along its path, the
    trail so far, the reference (dashed) and the errors.

    Parameters
    ----------
    result : SimulationResult
        The run.
    path : str or path-like
        Output file: ``.gif`` (Pillow, always available) or ``.mp4`` (needs ffmpeg).
    fps : int
        Frames per second of the animation.
    every : int, optional
        One frame every this many samples. Default: real time at ``fps`` when that gives
        at most ``max_frames`` frames, else faster (the title shows the speed-up).
    max_frames : int
        Upper bound on the number of frames when ``every`` is not given.
    progress : bool or callable, optional
        True: a tqdm progress bar on stderr (shown on a terminal only); False or None:
        nothing; a callable is called after each frame as ``progress(frames_done, n_frames)``.
    title : str, optional
        Title above the animation (default: vehicle and trajectory).
    dpi : int
        Resolution of each frame (the figure is 7 x 5.5 inches).

    Returns
    -------
    pathlib.Path
        ``path``. The file is written atomically: frames are rendered to a hidden
        temporary file ``.NAME.XXXXXXXX.part`` in the target's folder, renamed over
        ``path`` when complete; on any error, SIGINT or SIGTERM the temporary file is
        removed and an existing ``path`` is left unchanged.

    Raises
    ------
    ConfigError
        An unsupported suffix, ``.mp4`` without ffmpeg, or a non-positive ``fps`` / ``every``.
    ResultFileError
        The output folder does not exist, or the file could not be written.
    """
    from ..io.atomic import atomic_write, check_interrupted, sweep_stale_temp_files
    from ..io.files import as_path
    from ..validation import as_bool

    check_result("result", result)
    path = as_path("animation", path)
    if isinstance(progress, type):  # a class is callable, but no progress callback
        raise ArgumentTypeError(f"animate: progress: expected True, False or a callable, got the class "
                                f"{progress.__name__}")
    if progress is not None and not callable(progress):
        as_bool("progress", progress)
    check_title(title)
    positive_int("max_frames", max_frames)
    check_dpi(dpi)
    fmt = path.suffix.lower().lstrip(".")
    formats = animation_formats()
    if fmt not in ("gif", "mp4"):
        raise ConfigError(f"animation {describe(str(path))}: expected a file name ending in .gif or .mp4, got "
                          + (f"'.{fmt}'" if fmt else "no suffix"))
    if fmt not in formats:
        raise ConfigError(f"animation {describe(str(path))}: MP4 needs ffmpeg, which was not found on the PATH; "
                          f"install ffmpeg or write a .gif")
    if positive_int("fps", fps) > MAX_FPS:  # 10**400 overflowed the frame stride's float product
        raise ConfigError(f"fps: expected an integer <= {MAX_FPS} (a GIF frame lasts int(1000 / fps) ms), got "
                          f"{describe(fps)}")
    positive_int("every", every, optional=True)
    if len(result.t) == 0:
        raise ConfigError("animate: the result has no samples")
    folder = path.parent if str(path.parent) else Path(".")
    if not folder.is_dir():
        raise ResultFileError(f"animation {describe(str(path))}: folder {describe(str(folder))} does not exist")

    plt = _pyplot()
    t = np.asarray(result.t)
    stride = min(int(every), len(t)) if every is not None else _frame_stride(t, int(fps), max_frames)
    frames = np.arange(0, len(t), stride)
    if frames[-1] != len(t) - 1:
        frames = np.append(frames, len(t) - 1)
    speed = (t[-1] - t[0]) / max(len(frames) / fps, 1e-12) if len(t) > 1 else 1.0

    fig = plt.figure(figsize=(7, 5.5), dpi=dpi)
    ax = fig.add_axes((0.0, 0.08, 0.72, 0.84), projection="3d")
    ax_e = fig.add_axes((0.80, 0.55, 0.18, 0.33))
    ax_a = fig.add_axes((0.80, 0.12, 0.18, 0.33), sharex=ax_e)
    side = _setup_3d(ax, np.concatenate([np.asarray(result.p_n), np.asarray(result.ref_p_n)]))
    for lab in (ax.xaxis.label, ax.yaxis.label, ax.zaxis.label):
        lab.set_fontsize(8)
    ax.zaxis.label.set_text("Down [m]")
    ax.plot(*_plot_xyz(result.ref_p_n), color="tab:orange", ls="--", lw=1.2, label="reference")
    (trail,) = ax.plot([], [], [], color="k", lw=1.4, label="vehicle")
    ax.legend(loc="upper right", fontsize=7)
    pe, ae = _finite(result.position_error), _finite(np.degrees(result.attitude_error))
    ax_e.semilogy(t, np.maximum(pe, 1e-9), color="C0", lw=1)
    ax_a.plot(t, ae, color="C3", lw=1)
    ax_e.set_title("|x| [m]", fontsize=8)
    ax_a.set_title("attitude error [deg]", fontsize=8)
    ax_a.set_xlabel("t [s]", fontsize=8)
    for a in (ax_e, ax_a):
        a.tick_params(labelsize=7)
        a.minorticks_off()
    mark_e = ax_e.axvline(t[0], color="k", lw=0.8)
    mark_a = ax_a.axvline(t[0], color="k", lw=0.8)
    info = result.info
    head = title or f"{info.vehicle}: {info.trajectory}"
    text = fig.text(0.02, 0.96, "", fontsize=9, va="top")
    quivers: list = []
    length = 0.12 * side
    east, north, down = _plot_xyz(result.p_n)

    def draw(k):
        i = int(frames[k])
        trail.set_data_3d(east[: i + 1], north[: i + 1], down[: i + 1])
        for q in quivers:
            q.remove()
        quivers[:] = _draw_frames(ax, result.p_n, result.R_nb, np.array([i]), length)
        mark_e.set_xdata([t[i], t[i]])
        mark_a.set_xdata([t[i], t[i]])
        text.set_text(f"{head}\nt = {t[i]:.2f} s  (x{speed:.2g} speed)")

    bar = None
    callback = None
    if callable(progress):
        callback = progress
    elif progress:
        import sys

        from tqdm import tqdm

        bar = tqdm(total=len(frames), desc=f"animating {path.name}", unit="frame", leave=False, file=sys.stderr,
                   disable=None)

        def callback(done, total):
            bar.update(done - bar.n)

    sweep_stale_temp_files(path)
    rendered = None
    try:
        fd, rendered = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".part", dir=folder)
        os.close(fd)
        # Frames are rendered with signals live (Ctrl-C stops a long render at once); only
        # the rename is deferred, by atomic_write. One draw per frame (FuncAnimation.save
        # would draw each frame twice).
        writer = _writer(fmt, int(fps))
        with writer.saving(fig, rendered, dpi):
            for k in range(len(frames)):
                check_interrupted()  # a signal whose exception a library swallowed: it had rendered on (eighth fuzz run)
                draw(k)
                writer.grab_frame()
                if callback is not None:
                    callback(k + 1, len(frames))
        atomic_write(path, lambda tmp: os.replace(rendered, tmp))
    except (ConfigError, ResultFileError):
        raise
    except Exception as exc:
        raise ResultFileError(f"animation {describe(str(path))}: could not be written: {exc}") from exc
    finally:
        if rendered is not None:
            Path(rendered).unlink(missing_ok=True)
        if bar is not None:
            bar.close()
        plt.close(fig)
    return path
