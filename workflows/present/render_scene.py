"""A run's bodies at one time as a 3D image (pyvista, off-screen): the meshes, the stage, the camera.

:func:`load_snapshot` reads the VTK files of one time step of ``vtk/run.pvd`` (or, for
runs written before it existed, ``rocks.pvd`` and ``spheres.pvd``) into a
:class:`Snapshot`: rock polyhedra, rock spheres (generation >= 0) and the other spheres
(generation -1: the bed of a rockfall, the ball of a drop-weight test). Polyhedra of older
runs lacking ``mass_kg``, ``d_eq_m`` or ``generation`` get them from their bodies
(:func:`_with_body_fields`); their spheres carry no generation and are all drawn as bed.

:class:`Stage` fixes what every picture of a run looks at: the impact point, a parallel
(orthographic) projection whose scale is known in metres (so a scale bar is exact in the
picture plane), a view from azimuth -60 deg and elevation 25 deg, and the cut-away: bed
spheres within ``cut_radius_m`` of the impact axis, on the camera's side, are left out so
that fragments pushed into the bed can be seen. :func:`render_image` draws one snapshot
on a reusable off-screen plotter and returns the RGB array; colours follow generation
(categorical) or size (d_eq / D on a log scale, fixed range so pictures compare).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pandas as pd
import pyvista as pv
from matplotlib import colormaps, colors

from ..analysis.reading import density_from_params, read_pvd, read_vtk_bodies, read_vtk_mesh, snapshot_time
from ..run.rundir import read_params
from ..scene import kind as kinds

COLOR_MODES = ("generation", "size")
#: generation k is drawn in GENERATION_COLORS[k] (the last colour repeats for deeper generations)
GENERATION_COLORS = ("#9c7b55", "#e6550d", "#3182bd", "#31a354", "#756bb1", "#de2d26", "#636363")
BED_COLOR, BED_OPACITY = "#c9c4bb", 0.35
BALL_COLOR = "#8a9199"
SIZE_CMAP = "viridis"
VIEW_AZIMUTH_DEG, VIEW_ELEVATION_DEG = -60.0, 25.0


def check_color_by(color_by: str) -> str:
    """``color_by`` if it is one of :data:`COLOR_MODES`, else ValueError naming it."""
    if color_by not in COLOR_MODES:
        raise ValueError(f"color_by must be one of {', '.join(map(repr, COLOR_MODES))}, got {color_by!r}")
    return color_by


def generation_color(generation: int) -> str:
    return GENERATION_COLORS[min(max(int(generation), 0), len(GENERATION_COLORS) - 1)]


# --------------------------------------------------------------------------- snapshots
@dataclass
class Snapshot:
    """The bodies of one time step (meshes carry the VTK series' per-body fields)."""

    time_s: float
    rocks: pv.PolyData | None          # polyhedra, one closed surface per body (cell data)
    rock_spheres: pv.PolyData | None   # sphere fragments: points with radius (point data)
    others: pv.PolyData | None         # generation -1 spheres: bed grains or the ball
    _rock_table: pd.DataFrame | None = field(default=None, init=False, repr=False, compare=False)

    def rock_table(self) -> pd.DataFrame:
        """id, generation, mass_kg, d_eq_m and centre (x_m, y_m, z_m) of every rock body drawn
        (made once per snapshot: the stage and the bands both ask)."""
        if self._rock_table is None:
            self._rock_table = self._make_rock_table()
        return self._rock_table

    def _make_rock_table(self) -> pd.DataFrame:
        rows = []
        if self.rocks is not None and self.rocks.n_cells:
            cd = self.rocks.cell_data
            ids = np.asarray(cd["id"]).astype(int)
            centres = self.rocks.cell_centers().points
            for i in pd.unique(ids):
                sel = ids == i
                k = int(np.flatnonzero(sel)[0])
                c = centres[sel].mean(axis=0)
                rows.append(dict(id=int(i), generation=int(cd["generation"][k]), mass_kg=float(cd["mass_kg"][k]),
                                 d_eq_m=float(cd["d_eq_m"][k]), x_m=c[0], y_m=c[1], z_m=c[2]))
        if self.rock_spheres is not None and self.rock_spheres.n_points:
            pd_ = self.rock_spheres.point_data
            for k, p in enumerate(self.rock_spheres.points):
                rows.append(dict(id=int(pd_["id"][k]), generation=int(pd_["generation"][k]),
                                 mass_kg=float(pd_["mass_kg"][k]), d_eq_m=float(pd_["d_eq_m"][k]),
                                 x_m=p[0], y_m=p[1], z_m=p[2]))
        return pd.DataFrame(rows, columns=["id", "generation", "mass_kg", "d_eq_m", "x_m", "y_m", "z_m"])


def _series(run_dir: Path) -> pd.DataFrame:
    vtk = Path(run_dir) / "vtk"
    if (vtk / "run.pvd").exists():
        return read_pvd(vtk / "run.pvd")
    parts = [read_pvd(vtk / n) for n in ("rocks.pvd", "spheres.pvd") if (vtk / n).exists()]
    if not parts:
        raise ValueError(f"{vtk}: no run.pvd, rocks.pvd or spheres.pvd: the run wrote no VTK series")
    return pd.concat(parts, ignore_index=True)


def series_times(run_dir) -> np.ndarray:
    """The times (s) of the run's VTK steps, ascending."""
    return np.sort(_series(Path(run_dir))["time_s"].unique())


def load_snapshot(run_dir, time=None) -> Snapshot:
    """The bodies of the VTK step at or before ``time`` (s; None: the last step)."""
    return load_snapshots(run_dir, [time])[0]


def load_snapshots(run_dir, times) -> list:
    """The :class:`Snapshot` at or before each of ``times`` (s; None: the last step, "first":
    the first), the series read once."""
    series = _series(Path(run_dir))
    steps = series["time_s"].unique()
    return [_snapshot(run_dir, series, float(steps.min()) if t == "first" else
                      snapshot_time(steps, t, Path(run_dir) / "vtk")) for t in times]


def _snapshot(run_dir, series: pd.DataFrame, t: float) -> Snapshot:
    rocks, rock_spheres, others = [], [], []
    density = None
    for f in series.loc[series["time_s"] == t, "file"]:
        mesh = read_vtk_mesh(f)
        if mesh.n_cells and mesh.GetNumberOfPolys():
            if density is None:
                density = density_from_params(read_params(run_dir)) or math.nan
            rocks.append(_with_body_fields(mesh, Path(f), density))
            continue
        if "radius" not in mesh.point_data:
            raise ValueError(f"{f}: neither polyhedra nor spheres with a radius")
        gen = np.asarray(mesh.point_data["generation"]) if "generation" in mesh.point_data else np.full(mesh.n_points, -1)
        rock_spheres.append(mesh.extract_points(gen >= 0, adjacent_cells=False) if (gen >= 0).any() else None)
        others.append(mesh.extract_points(gen < 0, adjacent_cells=False) if (gen < 0).any() else None)

    def merged(meshes):
        meshes = [m for m in meshes if m is not None and m.n_points]
        if not meshes:
            return None
        if all(isinstance(m, pv.PolyData) and m.n_cells for m in meshes):  # polyhedra
            return meshes[0] if len(meshes) == 1 else meshes[0].append_polydata(*meshes[1:])
        pts = [_points(m) for m in meshes]
        return pts[0] if len(pts) == 1 else pts[0].append_polydata(*pts[1:])

    return Snapshot(float(t), merged(rocks), merged(rock_spheres), merged(others))


def _with_body_fields(mesh: pv.PolyData, path: Path, density_kg_per_m3: float) -> pv.PolyData:
    """Polyhedra with the per-body cell fields the pictures use: id (required), generation
    (0 when absent), d_eq_m and mass_kg (when absent: from the file's bodies, volume_m3 of
    ``read_vtk_bodies`` times the run's density, NaN when unknown)."""
    cd = mesh.cell_data
    if "id" not in cd:
        raise ValueError(f"{path}: polyhedra without an 'id' cell field: their bodies cannot be told apart")
    missing = [k for k in ("generation", "d_eq_m", "mass_kg") if k not in cd]
    if not missing:
        return mesh
    ids = np.asarray(cd["id"]).astype(int)
    if "generation" in missing:
        cd["generation"] = np.zeros(len(ids))
    if "d_eq_m" in missing or "mass_kg" in missing:
        bodies = read_vtk_bodies(path).set_index("id")
        volume = bodies["volume_m3"].reindex(ids).to_numpy(float)
        if "d_eq_m" in missing:
            cd["d_eq_m"] = bodies["d_eq_m"].reindex(ids).to_numpy(float)
        if "mass_kg" in missing:
            cd["mass_kg"] = volume * density_kg_per_m3
    return mesh


def _points(grid) -> pv.PolyData:
    """Point data of a point-only grid as PolyData."""
    out = pv.PolyData(np.asarray(grid.points))
    for k, v in grid.point_data.items():
        if k not in ("vtkOriginalPointIds",):
            out.point_data[k] = np.asarray(v)
    return out


# --------------------------------------------------------------------------- the stage
@dataclass
class Stage:
    """What every picture of one run looks at (metres)."""

    focal: np.ndarray             # the impact point: bed top above the bed centre (or the particle)
    block_size_m: float           # the rock's size (the scene kind's size_field: D, d)
    half_width_m: float           # half the picture width in the picture plane
    cut_radius_m: float           # bed spheres nearer the impact axis than this, camera side, are not drawn
    others_are_bed: bool          # the generation -1 spheres are a bed (else: the ball)
    aspect: float = 4.0 / 3.0     # picture width / height

    @property
    def view_direction(self) -> np.ndarray:
        """Unit vector from the focal point towards the camera."""
        az, el = math.radians(VIEW_AZIMUTH_DEG), math.radians(VIEW_ELEVATION_DEG)
        return np.array([math.cos(el) * math.cos(az), math.cos(el) * math.sin(az), math.sin(el)])

    def metres_per_pixel(self, width_px: int) -> float:
        return 2.0 * self.half_width_m / width_px


#: how far out (in D, each side of the bed's centre) a picture widens for pieces beyond the bed
RUN_OUT_FRAME_D = 10.0


def make_stage(run_dir, snapshots=(), aspect=4.0 / 3.0) -> Stage:
    """The stage of a run: framed on D and widened to hold every rock body of ``snapshots``.

    The picture is at least 2.6 D wide (the block and its crater), at most the bed's width or, when
    pieces came to rest beyond the bed, :data:`RUN_OUT_FRAME_D` D on each side.
    """
    params = read_params(run_dir)
    kind = kinds.of_params(params)
    D = kind.rock_size_m(params)
    snaps = list(snapshots)
    bed = next((s.others for s in snaps if s.others is not None), None)
    if kind.frame_on_bed and bed is not None:
        pts, r = np.asarray(bed.points), np.asarray(bed.point_data["radius"])
        lo, hi = pts.min(axis=0), pts.max(axis=0)
        focal = np.array([(lo[0] + hi[0]) / 2, (lo[1] + hi[1]) / 2, float((pts[:, 2] + r).max())])
        # the bed, or wider for the pieces handed on beyond it (the run-out, up to 10 D out)
        max_half = max(0.5 * float(max(hi[0] - lo[0], hi[1] - lo[1]) + 2 * r.max()), RUN_OUT_FRAME_D * D)
        others_are_bed = True
    else:
        table = pd.concat([s.rock_table() for s in snaps], ignore_index=True) if snaps else pd.DataFrame()
        focal = table[["x_m", "y_m", "z_m"]].to_numpy(float)[0] if len(table) else np.zeros(3)
        max_half, others_are_bed = 6.0 * D, False
    half = 1.3 * D
    for s in snaps:  # widen to every rock body (its centre plus its size) seen in these snapshots
        t = s.rock_table()
        if len(t):
            rel = t[["x_m", "y_m", "z_m"]].to_numpy(float) - focal
            half = max(half, float((np.abs(rel).max(axis=1) + t["d_eq_m"].to_numpy(float)).max()) * 1.1)
    return Stage(focal=focal, block_size_m=D, half_width_m=min(half, max_half), cut_radius_m=0.9 * D,
                 others_are_bed=others_are_bed, aspect=aspect)


# --------------------------------------------------------------------------- drawing
#: a sphere impostor for VTK's point-Gaussian mapper: each splat is a disc of the body's
#: radius shaded as a sphere lit from the upper left (one quad per sphere, not a mesh)
SPHERE_SPLAT = """//VTK::Color::Impl
float dist2 = dot(offsetVCVSOutput.xy, offsetVCVSOutput.xy);
if (dist2 > 1.0) { discard; }
vec3 sphereNormal = vec3(offsetVCVSOutput.xy, sqrt(1.0 - dist2));
float lambert = max(dot(sphereNormal, normalize(vec3(-0.35, 0.45, 0.82))), 0.0);
diffuseColor *= 0.3 + 0.7 * lambert;
ambientColor *= 0.3 + 0.7 * lambert;
"""


def _add_spheres(plotter, spheres: pv.DataSet, opacity: float = 1.0, color=None, rgb=None):
    """Spheres (points with point data ``radius``) as shaded impostors of their true radius."""
    pts = pv.PolyData(np.asarray(spheres.points, dtype=float))  # with one vertex cell per point
    pts.point_data["radius"] = np.asarray(spheres.point_data["radius"], dtype=float)
    if rgb is not None:
        pts.point_data["rgb"] = rgb
    actor = plotter.add_mesh(pts, style="points_gaussian", emissive=False, color=color,
                             scalars="rgb" if rgb is not None else None, rgb=rgb is not None, render=False,
                             show_scalar_bar=False)
    actor.mapper.scale_array = "radius"
    actor.mapper.scale_factor = 1.0
    actor.mapper.SetSplatShaderCode(SPHERE_SPLAT)
    # the quads only as large as the disc: VTK sizes them for a Gaussian's 3 sigma by default
    # (BoundScale 3, nine times the area), and the shader discarded 8 of every 9 fragments
    set_bound = getattr(actor.mapper, "SetBoundScale", None) or actor.mapper.SetTriangleScale  # VTK < 9.3
    set_bound(1.0)
    actor.prop.opacity = opacity
    return actor


def _cut_away(bed: pv.PolyData, stage: Stage) -> pv.PolyData:
    rel = np.asarray(bed.points) - stage.focal
    toward = stage.view_direction[:2] / np.linalg.norm(stage.view_direction[:2])
    radial = np.hypot(rel[:, 0], rel[:, 1])
    keep = ~((radial < stage.cut_radius_m) & (rel[:, :2] @ toward > -0.25 * stage.cut_radius_m))
    return bed.extract_points(keep, adjacent_cells=False) if not keep.all() else bed


def size_norm(stage: Stage, d_min_m: float | None) -> colors.LogNorm:
    """Colour scale of d_eq (m): from the smallest body size (or D/100) to D."""
    lo = d_min_m if d_min_m and 0 < d_min_m < stage.block_size_m else stage.block_size_m / 100
    return colors.LogNorm(vmin=lo, vmax=stage.block_size_m)


def _rgb(values: np.ndarray, ids: np.ndarray, color_by: str, norm) -> np.ndarray:
    """Colours of bodies: by generation (its hue; each body a little lighter or darker, fixed
    by its id, so that touching fragments of one generation stay apart), or by d_eq."""
    if color_by == "generation":
        base = np.array([colors.to_rgb(generation_color(g)) for g in values])
        shade = 0.78 + 0.4 * ((np.asarray(ids, dtype=np.int64) * 0.6180339887) % 1.0)
        return np.clip(base * shade[:, None], 0.0, 1.0)
    return colormaps[SIZE_CMAP](norm(np.clip(values, norm.vmin, norm.vmax)))[:, :3]


class SceneRenderer:
    """An off-screen plotter for one stage; :meth:`render` draws a snapshot and returns RGB pixels."""

    def __init__(self, stage: Stage, width_px: int = 800, color_by: str = "generation", d_min_m: float | None = None,
                 multi_samples: int = 0):
        self.stage, self.color_by = stage, check_color_by(color_by)
        self.width_px = int(width_px)
        self.height_px = int(round(self.width_px / stage.aspect))
        self.norm = size_norm(stage, d_min_m)
        theme = pv.themes.DocumentTheme()
        theme.multi_samples = int(multi_samples)
        with pv.vtk_verbosity("off"):  # VTK tries an X window first: "bad X server connection" before EGL
            self.plotter = pv.Plotter(off_screen=True, window_size=(self.width_px, self.height_px), theme=theme)
        if not multi_samples:
            self.plotter.disable_anti_aliasing()
        self.plotter.set_background("white")
        self.plotter.enable_parallel_projection()
        # translucent bed by plain blending: VTK's order-independent translucency (its default
        # without depth peeling) costs a third of the picture in extra full-screen passes
        # (docs/pictures.md, "What a picture costs")
        self.plotter.renderer.SetUseOIT(False)

    def retarget(self, stage: Stage, d_min_m: float | None = None):
        """Aim this renderer (same picture size) at another run's stage."""
        self.stage = stage
        self.norm = size_norm(stage, d_min_m)

    def _camera(self):
        cam = self.plotter.camera
        f = self.stage.focal
        cam.focal_point = tuple(f)
        cam.position = tuple(f + self.stage.view_direction * 20.0 * self.stage.half_width_m)
        cam.up = (0.0, 0.0, 1.0)
        cam.parallel_scale = self.stage.half_width_m / self.stage.aspect  # VTK: half the picture height
        self.plotter.renderer.ResetCameraClippingRange()

    def render(self, snap: Snapshot) -> np.ndarray:
        """RGB pixels (height, width, 3) of ``snap`` seen from the stage's camera."""
        pl = self.plotter
        pl.clear_actors()
        key = "generation" if self.color_by == "generation" else "d_eq_m"
        if snap.others is not None and snap.others.n_points:
            if self.stage.others_are_bed:
                bed = _cut_away(snap.others, self.stage)
                if bed.n_points:
                    _add_spheres(pl, bed, opacity=BED_OPACITY, color=BED_COLOR)
            else:
                _add_spheres(pl, snap.others, opacity=0.45, color=BALL_COLOR)
        if snap.rocks is not None and snap.rocks.n_cells:
            rocks = pv.PolyData(snap.rocks.points, faces=snap.rocks.faces)
            cd = snap.rocks.cell_data
            rocks.cell_data["rgb"] = _rgb(np.asarray(cd[key]), np.asarray(cd["id"]), self.color_by, self.norm)
            pl.add_mesh(rocks, scalars="rgb", rgb=True, show_edges=True, edge_color="#4d4036", line_width=0.5,
                        render=False, show_scalar_bar=False)
        if snap.rock_spheres is not None and snap.rock_spheres.n_points:
            _add_spheres(pl, snap.rock_spheres,
                         rgb=_rgb(np.asarray(snap.rock_spheres.point_data[key]),
                                  np.asarray(snap.rock_spheres.point_data["id"]), self.color_by, self.norm))
        self._camera()
        if not pl._first_time:
            pl.render()
        return np.asarray(pl.screenshot(return_img=True))

    def close(self):
        self.plotter.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
