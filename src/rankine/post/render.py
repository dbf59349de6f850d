"""Off-screen pictures and movies of a run: ``rankine render OUT``.

pyvista/VTK renders without a display through EGL (Mesa's software or a GPU driver). Each frame
shows the particles as shaded spheres (or, with ``surface``, the splashsurf meshes of
``rankine surface``, made on the way when missing) coloured by speed, vorticity magnitude or
density with one colour range for the whole movie, the walls (their far side, so the fluid stays
visible), the obstacles and the animated bodies at the frame's pose, a colour bar and the simulated
time. The default camera looks at the scene's bounds from the front-right-above, with "up"
against gravity; the movie plays in real time (the run's dataExportFPS) unless ``fps`` is given.

DIR/frame_NNNNN.png   (DIR defaults to OUT/render) one picture per frame, NNNNN the frame index
DIR/movie.mp4          H.264 (yuv420p, plays everywhere) of those pictures, via imageio-ffmpeg
"""
from __future__ import annotations

import contextlib
import math
import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..io.output import atomic, writing
from .rundir import Frame, RunDir, RunDirError

COLORS = {"speed": ("velocity", "speed [m/s]"), "vorticity": ("vorticity", "|vorticity| [1/s]"),
          "density": ("density", "density [kg/m^3]")}
VIEWS = ("iso", "front", "side", "top")
FLUID_CMAP = "viridis"


class RenderError(RunDirError):
    pass


def _pyvista():
    from ..extras import require

    os.environ.setdefault("VTK_DEFAULT_OPENGL_WINDOW", "vtkEGLRenderWindow")   # no X server needed
    pv = require("pyvista", "render")

    pv.OFF_SCREEN = True
    return pv


def scalar(arrays: dict[str, np.ndarray], color: str, where: str) -> np.ndarray:
    name, _ = COLORS[color]
    if name not in arrays:
        hint = " (run with a turbulence model or Configuration.computeVorticity)" if color == "vorticity" else ""
        raise RenderError(f"{where}: no {name!r} array to colour by{hint}")
    a = np.asarray(arrays[name], float)
    return np.linalg.norm(a, axis=1) if a.ndim == 2 else a


@dataclass
class Camera:
    position: np.ndarray
    focal: np.ndarray
    up: np.ndarray
    view_angle: float = 30.0

    def as_pyvista(self):
        return [tuple(self.position), tuple(self.focal), tuple(self.up)]

    def world_per_pixel(self, height_px: int) -> float:
        d = float(np.linalg.norm(self.position - self.focal))
        return 2.0 * d * math.tan(math.radians(self.view_angle) / 2) / height_px


def default_camera(lo, hi, gravity, view: str = "iso", aspect: float = 16 / 9) -> Camera:
    """A camera that frames the box [lo, hi] from ``view``, up against gravity."""
    lo, hi = np.asarray(lo, float), np.asarray(hi, float)
    g = np.asarray(gravity, float)
    k = int(np.argmax(np.abs(g))) if np.any(g) else 1
    up = np.zeros(3)
    up[k] = -np.sign(g[k]) if np.any(g) else 1.0
    a, b = [i for i in range(3) if i != k]
    if hi[a] - lo[a] < hi[b] - lo[b]:        # look across the long side
        a, b = b, a
    ea, eb = np.eye(3)[a], np.eye(3)[b]
    direction = {"iso": 0.5 * ea + 0.45 * up + 1.0 * eb, "front": eb + 0.15 * up, "side": ea + 0.15 * up,
                 "top": up + 1e-3 * eb}[view]
    direction /= np.linalg.norm(direction)
    center = 0.5 * (lo + hi)
    cam_up = up if view != "top" else -eb
    # the nearest distance at which all eight corners of the box are inside the view
    right = np.cross(-direction, cam_up)
    right /= np.linalg.norm(right)
    true_up = np.cross(right, -direction)
    tan_v = math.tan(math.radians(30.0) / 2)
    tan_h = tan_v * aspect
    corners = np.array([[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1]) for z in (lo[2], hi[2])]) - center
    # fit into the upper 84 % of the picture: the colour bar has the bottom strip
    dist = max(float(c @ direction + max(abs(c @ right) / tan_h, abs(c @ true_up) / (0.84 * tan_v)))
               for c in corners)
    dist *= 1.03
    focal = center - true_up * (0.16 * dist * tan_v)
    return Camera(focal + dist * direction, focal, cam_up)


def parse_camera(spec: str | None, run: RunDir, aspect: float) -> Camera:
    lo, hi = run.bounds()
    if spec is None or spec in VIEWS:
        return default_camera(lo, hi, run.gravity, spec or "iso", aspect)
    try:
        parts = spec.split(":")
        pos = np.array([float(c) for c in parts[0].split(",")])
        focal = np.array([float(c) for c in parts[1].split(",")]) if len(parts) > 1 else 0.5 * (lo + hi)
        if pos.shape != (3,) or focal.shape != (3,):
            raise ValueError
    except ValueError:
        raise RenderError(f"--camera {spec!r}: use one of {', '.join(VIEWS)}, or 'x,y,z' (position, m) or "
                          "'x,y,z:fx,fy,fz' (position and focal point)") from None
    up = default_camera(lo, hi, run.gravity).up
    return Camera(pos, focal, up)


@dataclass
class Scene:
    """What one picture shows (one frame of one run)."""
    run: RunDir
    frame: Frame
    color: str = "speed"
    surface: bool = False
    clim: tuple[float, float] = (0.0, 1.0)
    camera: Camera | None = None
    title: str = ""
    annotate: bool = True          # colour bar and time stamp (a comparison grid labels its own)
    opacity: float = 1.0           # of the fluid surface (below 1, bodies under the water show through it)


def _fluid(pv, sc: Scene):
    run, fr = sc.run, sc.frame
    if sc.surface:
        from .surface import surface_path

        import meshio
        path = surface_path(run, fr.index, "ply")
        if not path.exists():
            raise RenderError(f"{path}: missing surface mesh (rankine surface {run.path} makes it)")
        m = meshio.read(path)
        tris = next(c.data for c in m.cells if c.type == "triangle")
        pd = m.point_data
        arrays = {"velocity": np.stack([pd["vx"], pd["vy"], pd["vz"]], 1)} if "vx" in pd else {}
        if "wx" in pd:
            arrays["vorticity"] = np.stack([pd["wx"], pd["wy"], pd["wz"]], 1)
        if "density" in pd:
            arrays["density"] = pd["density"]
        faces = np.hstack([np.full((len(tris), 1), 3), tris]).ravel()
        mesh = pv.PolyData(np.asarray(m.points, float), faces)
        if len(m.points):
            mesh["value"] = scalar(arrays, sc.color, str(path))
        return mesh
    x, arrays = run.read_points(fr)
    cloud = pv.PolyData(x)
    cloud["value"] = scalar(arrays, sc.color, str(fr.path))
    return cloud


def draw(pl, pv, sc: Scene, size: tuple[int, int]):
    """Put one frame of one run into plotter ``pl`` (cleared first)."""
    pl.clear()
    pl.set_background("white")
    for v, f, body in sc.run.boundary_meshes(sc.frame):
        faces = np.hstack([np.full((len(f), 1), 3), f]).ravel()
        mesh = pv.PolyData(np.asarray(v, float), faces)
        if sc.run.is_wall(body):
            pl.add_mesh(mesh, color="#c8c8c8", culling="front", smooth_shading=False)
        else:
            pl.add_mesh(mesh, color="#8a8a8a", smooth_shading=True)
    fluid = _fluid(pv, sc)
    bar = dict(title=COLORS[sc.color][1], n_labels=5, fmt="%.3g", color="black", vertical=False,
               position_x=0.3, position_y=0.015, width=0.4, height=0.07, title_font_size=14, label_font_size=12)
    if fluid.n_points:
        if sc.surface:
            pl.add_mesh(fluid, scalars="value", cmap=FLUID_CMAP, clim=sc.clim, smooth_shading=True,
                        scalar_bar_args=bar, specular=0.3, show_scalar_bar=sc.annotate, opacity=sc.opacity)
        else:
            px = sc.camera.world_per_pixel(size[1]) if sc.camera else 1.0
            ps = max(2.0, 1.3 * 2.0 * sc.run.radius / px)
            pl.add_mesh(fluid, scalars="value", cmap=FLUID_CMAP, clim=sc.clim, point_size=ps,
                        render_points_as_spheres=True, scalar_bar_args=bar, show_scalar_bar=sc.annotate)
    if sc.annotate:
        pl.add_text(f"t = {sc.frame.time:.3f} s" + (f"   {sc.title}" if sc.title else ""), position="upper_left",
                    font_size=12, color="black")
    if sc.camera is not None:
        pl.camera_position = sc.camera.as_pyvista()
        pl.camera.view_angle = sc.camera.view_angle


def color_range(run: RunDir, frames: list[Frame], color: str) -> tuple[float, float]:
    """One range for a whole movie: from 0 (speed, vorticity) or the 1st percentile (density) to
    the 99.5th percentile over the frames."""
    hi, lo = [], []
    for fr in frames:
        _, arrays = run.read_points(fr)
        a = scalar(arrays, color, str(fr.path))
        if len(a):
            hi.append(np.percentile(a, 99.5))
            lo.append(np.percentile(a, 1.0))
    if not hi:
        return 0.0, 1.0
    top = float(max(hi))
    bottom = float(min(lo)) if color == "density" else 0.0
    return bottom, top if top > bottom else bottom + 1.0


def plotter(size: tuple[int, int]):
    pv = _pyvista()
    try:
        pl = pv.Plotter(off_screen=True, window_size=list(size))
    except Exception as exc:          # no EGL/GL library
        raise RenderError(f"off-screen rendering is not available ({exc}); on Debian/Ubuntu install "
                          "libegl1 and libgl1-mesa-dri") from None
    return pv, pl


def render_run(out, surface: bool = False, color: str = "speed", camera: str | None = None,
               fps: float | None = None, size: tuple[int, int] = (1280, 720), frames: str | None = None,
               outdir=None, movie: bool = True, clim: tuple[float, float] | None = None, progress=None,
               opacity: float = 1.0):
    """Render the selected frames of ``out`` to PNGs (and an MP4); returns (pngs, mp4 path or None)."""
    if color not in COLORS:
        raise RenderError(f"--color {color!r}: choose one of {', '.join(COLORS)}")
    if size[0] < 16 or size[1] < 16 or size[0] % 2 or size[1] % 2:
        raise RenderError(f"--size {size[0]}x{size[1]}: width and height must be even and at least 16 pixels")
    run = RunDir(out)
    chosen = run.select(frames)
    if surface:
        from .surface import surface_run
        surface_run(out, "ply", frames, progress=progress, skip_existing=True)
    cam = parse_camera(camera, run, size[0] / size[1])
    clim = clim or color_range(run, chosen, color)
    dest = Path(outdir) if outdir else run.path / "render"
    dest.mkdir(parents=True, exist_ok=True)
    pv, pl = plotter(size)
    pngs = []
    try:
        for fr in (progress(chosen) if progress else chosen):
            draw(pl, pv, Scene(run, fr, color, surface, clim, cam, opacity=opacity), size)
            path = dest / f"frame_{fr.index:05d}.png"
            save_png(path, pl.screenshot(return_img=True))
            pngs.append(path)
    finally:
        pl.close()
    mp4 = write_movie(pngs, dest / "movie.mp4", fps or run.fps) if movie and pngs else None
    return pngs, mp4


def write_movie(pngs: list[Path], path: Path, fps: float) -> Path:
    """H.264 MP4 of PNG pictures of one size (imageio-ffmpeg's own ffmpeg binary)."""
    from ..extras import require

    imageio_ffmpeg = require("imageio_ffmpeg", "render")
    Image = require("PIL.Image", "render")

    def rgb(p):
        return np.asarray(Image.open(p).convert("RGB"))

    h, w = rgb(pngs[0]).shape[:2]
    tmp = path.with_name(path.stem + ".tmp.mp4")
    try:
        with writing(path):
            writer = imageio_ffmpeg.write_frames(str(tmp), (w, h), fps=float(fps), codec="libx264",
                                                 pix_fmt_out="yuv420p", quality=8, macro_block_size=2,
                                                 ffmpeg_log_level="error")
            writer.send(None)
            for p in pngs:
                writer.send(np.ascontiguousarray(rgb(p)))
            writer.close()
            os.replace(tmp, path)
    finally:
        with contextlib.suppress(OSError):
            tmp.unlink(missing_ok=True)
    return path


def save_png(path: Path, image: np.ndarray) -> Path:
    """An RGB(A) array as a PNG, atomically (OutputError when it cannot be written)."""
    from ..extras import require

    Image = require("PIL.Image", "render")
    with atomic(path) as tmp:
        Image.fromarray(np.asarray(image)).save(tmp, format="PNG")
    return path
