"""Fixed Eulerian probes (methods.md §10; seed §III, first approach).

Three layers:

* :class:`ProbeLayout` / :func:`build_layout` — where the nodes are: vertical columns of nodes
  for the depth-averaging grid, the x = 11.4 m transect, the profile stations and the water-level
  gauges, all derived from the case config and the bed function.
* :func:`gather_probe_samples` (Numba kernel) and :class:`ProbeSampler` — at each sampling time
  every node gathers from the fluid particles within 2h::

      α_n = Σ_b V_b W(|r_n − r_b|, h),            V_b = m_b / ρ_b   (kernel completeness)
      A_n = Σ_b V_b A_b W(|r_n − r_b|, h) / α_n   for A in (u, v, w, p, ρ)   (Shepard-normalised)

  The seed's eq. (4) is the unnormalised sum Σ_b m_b A_b/ρ_b W_nb = α_n A_n; storing α_n lets
  either be recovered.  Nodes with α_n < α_wet (averaging.wet_threshold, default 0.5) are dry:
  their quantities are NaN and only α_n is kept.  Nodes are hashed to the solver's cells once
  (they never move and are never sorted) and never act on particles.  Samples are buffered and
  flushed atomically as raw segments ``run/probes/seg_XXXXXXXX.npz`` (DESIGN.md, "Solver run
  directory").
* :func:`extract_probes` — raw segments to CF-1.11 netCDF (DESIGN.md, "Probe netCDF"), with the
  water level η per column from the α = α_wet crossing (:func:`water_level_from_alpha`).
"""

from __future__ import annotations

import contextlib
import hashlib
import math
import re
import zipfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

import numpy as np
from numba import njit, prange

from .atomic import atomic_path
from .errors import ConfigError, DataError
from .sph.cells import CellGrid, cell_coordinates, linear_cell_index
from .sph.kernels import wendland_normalisation, wendland_shape

#: Column groups, in node order.
GROUPS = ("grid", "transect", "profiles", "gauges")
#: Columns of a raw sample: node quantities in this order.
SAMPLE_FIELDS = ("u", "v", "w", "p", "rho", "alpha")
N_FIELDS = len(SAMPLE_FIELDS)
LAYOUT_FORMAT_VERSION = 1
SEGMENT_PATTERN = re.compile(r"^seg_(\d{8})\.npz$")
#: Tolerance on lattice end points and column tops (m): absorbs binary rounding of 0.1-type steps.
_LATTICE_TOL = 1e-9


# --------------------------------------------------------------------------------------------
# Layout
# --------------------------------------------------------------------------------------------
@dataclass
class ProbeColumns:
    """One group of vertical node columns.

    x_m, y_m, bed_elevation_m: (n_col,) column position and bed elevation above the tank floor;
    names: (n_col,) station names (profiles) or '' ; z_m: (n_col, n_lev) node elevations above the
    tank floor, NaN-padded above a column's top node; node_index: (n_col, n_lev) int64 row of the
    node in ``ProbeLayout.nodes_m``, −1 where padded.
    """

    x_m: np.ndarray
    y_m: np.ndarray
    bed_elevation_m: np.ndarray
    names: np.ndarray
    z_m: np.ndarray
    node_index: np.ndarray

    @property
    def n_columns(self) -> int:
        return int(self.x_m.size)

    @property
    def n_levels(self) -> int:
        return int(self.z_m.shape[1])

    @property
    def n_nodes(self) -> int:
        return int(np.count_nonzero(self.node_index >= 0))


@dataclass
class ProbeLayout:
    """All probe nodes of a case at one particle spacing.

    nodes_m: (n_nodes, d) float64 node positions; d = 2: (x, z) on the line y = line_y_m,
    d = 3: (x, y, z).  groups: "grid", "transect", "profiles", "gauges" → :class:`ProbeColumns`
    (2D cases have empty transect and profiles).  dropped: per group, the number of configured
    columns that got no node (bed above the measured top SWL + top_above_swl_m).
    """

    dim: int
    nodes_m: np.ndarray
    groups: dict[str, ProbeColumns]
    particle_spacing_m: float
    still_water_level_m: float
    line_y_m: float = float("nan")
    transect_x_m: float = float("nan")
    dropped: dict[str, int] = field(default_factory=lambda: {g: 0 for g in GROUPS})

    @property
    def n_nodes(self) -> int:
        return int(self.nodes_m.shape[0])

    def summary(self) -> dict:
        """Counts per group: {group: {columns, levels, nodes, dropped_columns}, total_nodes}."""
        out: dict = {}
        for g in GROUPS:
            cols = self.groups[g]
            out[g] = {"columns": cols.n_columns, "levels": cols.n_levels, "nodes": cols.n_nodes,
                      "dropped_columns": int(self.dropped.get(g, 0))}
        out["total_nodes"] = self.n_nodes
        return out

    def digest(self) -> str:
        """Short sha256 of the node positions (to tie checkpoints/segments to a layout)."""
        return hashlib.sha256(np.ascontiguousarray(self.nodes_m, dtype=np.float64).tobytes()
                              ).hexdigest()[:16]

    # -- persistence ------------------------------------------------------------------------
    def save(self, path) -> None:
        """Write the layout as an npz file, atomically."""
        arrays = {
            "format_version": np.int64(LAYOUT_FORMAT_VERSION),
            "dim": np.int64(self.dim),
            "nodes_m": self.nodes_m,
            "particle_spacing_m": np.float64(self.particle_spacing_m),
            "still_water_level_m": np.float64(self.still_water_level_m),
            "line_y_m": np.float64(self.line_y_m),
            "transect_line_x_m": np.float64(self.transect_x_m),
        }
        for g in GROUPS:
            c = self.groups[g]
            arrays[f"{g}_x_m"] = c.x_m
            arrays[f"{g}_y_m"] = c.y_m
            arrays[f"{g}_bed_elevation_m"] = c.bed_elevation_m
            arrays[f"{g}_names"] = np.asarray(c.names, dtype=np.str_)
            arrays[f"{g}_z_m"] = c.z_m
            arrays[f"{g}_node_index"] = c.node_index
            arrays[f"{g}_dropped"] = np.int64(self.dropped.get(g, 0))
        with atomic_path(path) as tmp, open(tmp, "wb") as fh:
            np.savez(fh, **arrays)

    @classmethod
    def load(cls, path) -> "ProbeLayout":
        """Read a layout written by :meth:`save`; DataError if missing, corrupt or inconsistent."""
        path = Path(path)
        try:
            with np.load(path, allow_pickle=False) as npz:
                data = {k: npz[k] for k in npz.files}
        except FileNotFoundError:
            raise DataError(f"probe layout {path} not found (written by the simulate stage)") from None
        except (OSError, ValueError, zipfile.BadZipFile, EOFError, NotImplementedError, RuntimeError) as exc:
            raise DataError(f"probe layout {path} is unreadable or corrupt ({exc})") from None
        try:
            version = int(data["format_version"])
            if version != LAYOUT_FORMAT_VERSION:
                raise DataError(f"probe layout {path} has format version {version}, expected "
                                f"{LAYOUT_FORMAT_VERSION}")
            dim = int(data["dim"])
            nodes = np.asarray(data["nodes_m"], dtype=np.float64)
            groups, dropped = {}, {}
            for g in GROUPS:
                groups[g] = ProbeColumns(
                    x_m=np.asarray(data[f"{g}_x_m"], dtype=np.float64),
                    y_m=np.asarray(data[f"{g}_y_m"], dtype=np.float64),
                    bed_elevation_m=np.asarray(data[f"{g}_bed_elevation_m"], dtype=np.float64),
                    names=np.asarray(data[f"{g}_names"]).astype(str),
                    z_m=np.asarray(data[f"{g}_z_m"], dtype=np.float64),
                    node_index=np.asarray(data[f"{g}_node_index"], dtype=np.int64))
                dropped[g] = int(data[f"{g}_dropped"])
            layout = cls(dim=dim, nodes_m=nodes, groups=groups,
                         particle_spacing_m=float(data["particle_spacing_m"]),
                         still_water_level_m=float(data["still_water_level_m"]),
                         line_y_m=float(data["line_y_m"]), transect_x_m=float(data["transect_line_x_m"]),
                         dropped=dropped)
        except KeyError as exc:
            raise DataError(f"probe layout {path} lacks array {exc.args[0]!r}") from None
        layout.check(str(path))
        return layout

    def check(self, where: str = "probe layout") -> None:
        """Consistency of shapes and indices; DataError naming ``where`` otherwise."""
        if self.dim not in (2, 3) or self.nodes_m.ndim != 2 or self.nodes_m.shape[1] != self.dim:
            raise DataError(f"{where}: nodes_m has shape {self.nodes_m.shape}, expected (n, {self.dim})")
        seen = np.zeros(self.n_nodes, dtype=bool)
        for g in GROUPS:
            c = self.groups[g]
            n = c.x_m.size
            if not (c.y_m.shape == c.bed_elevation_m.shape == c.names.shape == (n,)
                    and c.z_m.ndim == 2 and c.z_m.shape[0] == n and c.node_index.shape == c.z_m.shape):
                raise DataError(f"{where}: group {g} has inconsistent array shapes")
            idx = c.node_index[c.node_index >= 0]
            if idx.size and (idx.max() >= self.n_nodes or seen[idx].any()):
                raise DataError(f"{where}: group {g} has node indices out of range or shared")
            seen[idx] = True
            valid = c.node_index >= 0
            if not np.array_equal(valid, np.isfinite(c.z_m)):
                raise DataError(f"{where}: group {g}: z padding does not match node_index padding")
            if idx.size and not np.allclose(self.nodes_m[c.node_index[valid], -1], c.z_m[valid],
                                            rtol=0.0, atol=1e-12):
                raise DataError(f"{where}: group {g}: node elevations do not match z")
        if not seen.all():
            raise DataError(f"{where}: {int((~seen).sum())} nodes belong to no column")


def lattice(start_m: float, stop_m: float, step_m: float) -> np.ndarray:
    """start, start + step, … up to stop inclusive (when stop falls on the lattice, to 1e-9 m)."""
    if stop_m < start_m - _LATTICE_TOL:
        return np.empty(0)
    n = int(math.floor((stop_m - start_m) / step_m + _LATTICE_TOL / step_m)) + 1
    return np.round(start_m + step_m * np.arange(n), 12)


def column_levels(bed_elevation_m: np.ndarray, first_node_height_m: float, vertical_spacing_m: float,
                  top_elevation_m: float) -> np.ndarray:
    """Node elevations per column: bed + first_node_height + k·vertical_spacing ≤ top.

    Returns (n_col, n_lev) float64, NaN-padded; n_lev is the largest count (0 if no column has a
    node).
    """
    z0 = np.asarray(bed_elevation_m, dtype=np.float64) + first_node_height_m
    counts = np.where(z0 <= top_elevation_m + _LATTICE_TOL,
                      np.floor((top_elevation_m - z0) / vertical_spacing_m
                               + _LATTICE_TOL / vertical_spacing_m) + 1, 0).astype(np.int64)
    n_lev = int(counts.max()) if counts.size else 0
    k = np.arange(n_lev)
    z = z0[:, None] + vertical_spacing_m * k[None, :]
    return np.where(k[None, :] < counts[:, None], np.round(z, 12), np.nan)


def build_layout(case_cfg: dict, particle_spacing_m: float,
                 bed_fn: Callable[[np.ndarray, np.ndarray], np.ndarray],
                 still_water_level_m: float) -> ProbeLayout:
    """The probe nodes of a case from its ``probes`` config section.

    Each column at (x, y) has nodes at z_k = z_bed + first_node_height_ratio·dx + k·vertical_spacing_m
    for z_k ≤ SWL + top_above_swl_m (nothing is measured above that top); a column whose first
    node would be above the top gets no node and is dropped (counted in ``layout.dropped``).

    Groups (node order grid, transect, profiles, gauges; within a group column by column, each
    column bottom to top):

    * grid: the lattice x_min..x_max × y_min..y_max at spacing_x/spacing_y (ends included when on
      the lattice), ordered y-major (x varies fastest);
    * transect: x = transect.x_m, y on the lattice y_min..y_max;
    * profiles: one column per station (name, x_m, y_m);
    * gauges: along each of gauges.lines_y_m, x on the lattice x_min..x_max, same vertical spacing
      (η only is used downstream).

    2D cases (``dimensions: 2``, nodes (x, z) on y = line_y_m): grid columns on the grid's x
    lattice, gauges on the gauges' x lattice, both on the case's line only; no transect/profiles.

    ``bed_fn(x, y)`` is vectorised (arrays in, z_bed array out), e.g.
    ``lambda x, y: bathymetry.bed_elevation_grid(x, y, bathymetry.bed_parameters(case_cfg))``.
    """
    dim = int(case_cfg["dimensions"])
    cfg = case_cfg["probes"]
    dx = float(particle_spacing_m)
    dz = float(cfg["vertical_spacing_m"])
    first = float(cfg["first_node_height_ratio"]) * dx
    top = float(still_water_level_m) + float(cfg["top_above_swl_m"])
    if dz <= 0.0 or dx <= 0.0:
        raise ConfigError("probes.vertical_spacing_m and the particle spacing must be positive")

    specs: dict[str, tuple[np.ndarray, np.ndarray, np.ndarray]] = {}
    gcfg = cfg["grid"]
    gx = lattice(gcfg["x_min_m"], gcfg["x_max_m"], gcfg["spacing_x_m"])
    line_y = float(case_cfg["line_y_m"]) if dim == 2 else float("nan")
    transect_x = float("nan")
    if dim == 2:
        specs["grid"] = (gx, np.full(gx.size, line_y), np.full(gx.size, "", dtype=object))
        ga = cfg["gauges"]
        ux = lattice(ga["x_min_m"], ga["x_max_m"], ga["spacing_x_m"])
        specs["gauges"] = (ux, np.full(ux.size, line_y), np.full(ux.size, "", dtype=object))
        specs["transect"] = specs["profiles"] = (np.empty(0), np.empty(0), np.empty(0, dtype=object))
    else:
        gy = lattice(gcfg["y_min_m"], gcfg["y_max_m"], gcfg["spacing_y_m"])
        X, Y = np.meshgrid(gx, gy)  # (ny, nx): y-major, x fastest
        specs["grid"] = (X.ravel(), Y.ravel(), np.full(X.size, "", dtype=object))
        tcfg = cfg.get("transect")
        if tcfg:
            transect_x = float(tcfg["x_m"])
            ty = lattice(tcfg["y_min_m"], tcfg["y_max_m"], tcfg["spacing_y_m"])
            specs["transect"] = (np.full(ty.size, transect_x), ty, np.full(ty.size, "", dtype=object))
        else:
            specs["transect"] = (np.empty(0), np.empty(0), np.empty(0, dtype=object))
        stations = cfg.get("profiles") or []
        specs["profiles"] = (np.array([float(s["x_m"]) for s in stations]),
                             np.array([float(s["y_m"]) for s in stations]),
                             np.array([str(s["name"]) for s in stations], dtype=object))
        ga = cfg["gauges"]
        ux = lattice(ga["x_min_m"], ga["x_max_m"], ga["spacing_x_m"])
        lines = [float(v) for v in ga["lines_y_m"]]
        specs["gauges"] = (np.tile(ux, len(lines)), np.repeat(lines, ux.size),
                           np.full(ux.size * len(lines), "", dtype=object))

    groups: dict[str, ProbeColumns] = {}
    dropped: dict[str, int] = {}
    node_blocks = []
    offset = 0
    for g in GROUPS:
        x, y, names = specs[g]
        x = np.asarray(x, dtype=np.float64)
        y = np.asarray(y, dtype=np.float64)
        bed = (np.asarray(bed_fn(x, y), dtype=np.float64).reshape(x.shape) if x.size
               else np.empty(0))
        z = column_levels(bed, first, dz, top) if x.size else np.empty((0, 0))
        keep = np.isfinite(z[:, 0]) if z.shape[1] else np.zeros(x.size, dtype=bool)
        dropped[g] = int(x.size - keep.sum())
        x, y, bed, names, z = x[keep], y[keep], bed[keep], names[keep], z[keep]
        if z.shape[0]:
            z = z[:, : int(np.isfinite(z).sum(axis=1).max())]
        else:
            z = np.empty((0, 0))
        valid = np.isfinite(z)
        node_index = np.full(z.shape, -1, dtype=np.int64)
        node_index[valid] = offset + np.arange(int(valid.sum()))
        offset += int(valid.sum())
        col, _lev = np.nonzero(valid)  # row-major: column by column, bottom to top
        if dim == 2:
            node_blocks.append(np.column_stack([x[col], z[valid]]))
        else:
            node_blocks.append(np.column_stack([x[col], y[col], z[valid]]))
        groups[g] = ProbeColumns(x_m=x, y_m=y, bed_elevation_m=bed,
                                 names=np.asarray(names, dtype=str), z_m=z, node_index=node_index)
    nodes = (np.concatenate(node_blocks, axis=0) if offset else np.empty((0, dim)))
    layout = ProbeLayout(dim=dim, nodes_m=np.ascontiguousarray(nodes, dtype=np.float64),
                         groups=groups, particle_spacing_m=dx,
                         still_water_level_m=float(still_water_level_m), line_y_m=line_y,
                         transect_x_m=transect_x, dropped=dropped)
    layout.check()
    return layout


def probe_file_names(case_cfg: dict) -> list[str]:
    """The netCDF files :func:`extract_probes` writes for a case (for Snakemake outputs)."""
    names = ["grid.nc"]
    if int(case_cfg["dimensions"]) == 3:
        cfg = case_cfg["probes"]
        if cfg.get("transect"):
            names.append(transect_file_name(float(cfg["transect"]["x_m"])))
        if cfg.get("profiles"):
            names.append("profiles.nc")
    names.append("gauges.nc")
    return names


def transect_file_name(x_m: float) -> str:
    """``transect_x{x:g}.nc``, e.g. transect_x11.4.nc."""
    return f"transect_x{x_m:g}.nc"


# --------------------------------------------------------------------------------------------
# Gather kernel
# --------------------------------------------------------------------------------------------
@njit(cache=True)
def node_cell_coordinates(nodes, origin, cell_size, shape):
    """(n, 3) int64 cell coordinates (cx, cy, cz) of fixed nodes, clamped into the grid."""
    n, dim = nodes.shape
    out = np.empty((n, 3), dtype=np.int64)
    for i in range(n):
        cx, cy, cz = cell_coordinates(nodes[i], origin, cell_size, shape, dim)
        out[i, 0] = cx
        out[i, 1] = cy
        out[i, 2] = cz
    return out


@njit(cache=True, parallel=True)
def gather_probe_samples(nodes, node_cells, positions, velocities, densities, pressures, masses,
                         cell_start, shape, smoothing_length, wet_threshold, out):
    """SPH interpolation at fixed nodes (methods.md §10; seed eq. 4, Shepard-normalised).

    For node n, over fluid particles b within 2h found in the 3^d cells around the node's cell::

        α_n = Σ_b V_b W_nb,   V_b = m_b / ρ_b
        A_n = Σ_b V_b A_b W_nb / α_n,   A ∈ (u, v, w, p, ρ)

    with the Wendland C2 kernel W_nb = W(|r_n − r_b|, h).  Writes ``out[n] = [u, v, w, p, ρ, α]``;
    where α_n < wet_threshold the node is dry: u..ρ are NaN, α is kept.  2D (positions (x, z),
    velocities (u, w)): v = 0.

    Requires the particle arrays sorted by cell (particles of linear cell c are
    ``cell_start[c] .. cell_start[c+1]-1``) and cells of side ≥ 2h; node_cells from
    :func:`node_cell_coordinates` on the same grid.  ``out`` may be float64 or float32.
    """
    n_nodes, dim = nodes.shape
    norm = wendland_normalisation(smoothing_length, dim)
    support2 = (2.0 * smoothing_length) ** 2
    inv_h = 1.0 / smoothing_length
    nx, ny, nz = shape[0], shape[1], shape[2]
    dy_lo = -1 if dim == 3 else 0
    dy_hi = 1 if dim == 3 else 0
    for n in prange(n_nodes):
        rx = nodes[n, 0]
        ry = nodes[n, 1] if dim == 3 else 0.0
        rz = nodes[n, dim - 1]
        cx0, cy0, cz0 = node_cells[n, 0], node_cells[n, 1], node_cells[n, 2]
        z_lo = max(cz0 - 1, 0)
        z_hi = min(cz0 + 1, nz - 1)
        alpha = 0.0
        su = 0.0
        sv = 0.0
        sw = 0.0
        sp = 0.0
        sr = 0.0
        for cx in range(max(cx0 - 1, 0), min(cx0 + 1, nx - 1) + 1):
            for cy in range(max(cy0 + dy_lo, 0), min(cy0 + dy_hi, ny - 1) + 1):
                # cz varies fastest in the linear index: the 3 cells of a (cx, cy) stack are one
                # contiguous run of particles.
                b0 = cell_start[linear_cell_index(cx, cy, z_lo, shape)]
                b1 = cell_start[linear_cell_index(cx, cy, z_hi, shape) + 1]
                for b in range(b0, b1):
                    ex = rx - positions[b, 0]
                    ez = rz - positions[b, dim - 1]
                    r2 = ex * ex + ez * ez
                    if dim == 3:
                        ey = ry - positions[b, 1]
                        r2 += ey * ey
                    if r2 >= support2:
                        continue
                    vw = masses[b] / densities[b] * norm * wendland_shape(math.sqrt(r2) * inv_h)
                    alpha += vw
                    su += vw * velocities[b, 0]
                    if dim == 3:
                        sv += vw * velocities[b, 1]
                    sw += vw * velocities[b, dim - 1]
                    sp += vw * pressures[b]
                    sr += vw * densities[b]
        if alpha >= wet_threshold and alpha > 0.0:
            inv = 1.0 / alpha
            out[n, 0] = su * inv
            out[n, 1] = sv * inv
            out[n, 2] = sw * inv
            out[n, 3] = sp * inv
            out[n, 4] = sr * inv
        else:
            out[n, 0] = np.nan
            out[n, 1] = np.nan
            out[n, 2] = np.nan
            out[n, 3] = np.nan
            out[n, 4] = np.nan
        out[n, 5] = alpha


# --------------------------------------------------------------------------------------------
# Sampler and raw segments
# --------------------------------------------------------------------------------------------
def segment_path(run_dir, first_index: int) -> Path:
    """``run_dir/probes/seg_{first_index:08d}.npz``."""
    return Path(run_dir) / "probes" / f"seg_{int(first_index):08d}.npz"


def list_segments(run_dir) -> list[tuple[int, Path]]:
    """(first_index, path) of the raw segments in ``run_dir/probes``, sorted by first_index."""
    seg_dir = Path(run_dir) / "probes"
    if not seg_dir.is_dir():
        return []
    found = []
    for p in seg_dir.iterdir():
        m = SEGMENT_PATTERN.match(p.name)
        if m:
            found.append((int(m.group(1)), p))
    return sorted(found)


def read_segment(path, n_nodes: int | None = None, *, samples: bool = True):
    """(first_index, time_s, samples or None) of one segment; DataError naming the file if it is
    truncated, corrupt or inconsistent (wrong node count, non-increasing times)."""
    path = Path(path)
    try:
        with np.load(path, allow_pickle=False) as npz:
            first = int(npz["first_index"])
            time_s = np.asarray(npz["time_s"], dtype=np.float64)
            data = np.asarray(npz["samples"]) if samples else None
            shape = data.shape if samples else None
            if not samples:  # the header only: shape without reading the array
                with npz.zip.open("samples.npy") as fh:
                    version = np.lib.format.read_magic(fh)
                    read_header = (np.lib.format.read_array_header_1_0 if version == (1, 0)
                                   else np.lib.format.read_array_header_2_0)
                    shape = read_header(fh)[0]
    except FileNotFoundError:
        raise DataError(f"probe segment {path} disappeared while reading") from None
    except (OSError, ValueError, KeyError, zipfile.BadZipFile, EOFError, NotImplementedError,
            RuntimeError) as exc:
        raise DataError(f"probe segment {path} is truncated or corrupt ({type(exc).__name__}: {exc})"
                        ) from None
    m = SEGMENT_PATTERN.match(path.name)
    if m and int(m.group(1)) != first:
        raise DataError(f"probe segment {path}: first_index {first} does not match its name")
    if len(shape) != 3 or shape[0] != time_s.size or shape[2] != N_FIELDS or time_s.size == 0:
        raise DataError(f"probe segment {path}: samples shape {shape} inconsistent with "
                        f"{time_s.size} times and {N_FIELDS} fields")
    if n_nodes is not None and shape[1] != n_nodes:
        raise DataError(f"probe segment {path} has {shape[1]} nodes but the layout has {n_nodes}")
    if time_s.size > 1 and not np.all(np.diff(time_s) > 0):
        raise DataError(f"probe segment {path}: times are not increasing")
    return first, time_s, data


def write_segment(path, first_index: int, time_s: np.ndarray, samples: np.ndarray) -> None:
    """Write one raw segment npz atomically (arrays time_s, samples float32, first_index)."""
    with atomic_path(path) as tmp, open(tmp, "wb") as fh:
        np.savez(fh, time_s=np.asarray(time_s, dtype=np.float64),
                 samples=np.asarray(samples, dtype=np.float32), first_index=np.int64(first_index))


def check_segments(run_dir, n_nodes: int, stop_index: int | None = None
                   ) -> list[tuple[int, int, Path]]:
    """Check that the segments cover samples 0, 1, … contiguously (no gap, no overlap) and, with
    ``stop_index``, end exactly there.  Returns [(first_index, n_samples, path)]."""
    out = []
    expected = 0
    for first, path in list_segments(run_dir):
        _, time_s, _ = read_segment(path, n_nodes, samples=False)
        if first != expected:
            what = "gap" if first > expected else "overlap (duplicate samples)"
            raise DataError(f"probe segments in {Path(run_dir) / 'probes'}: {what} at sample "
                            f"{expected}: next segment {path.name} starts at {first}")
        out.append((first, time_s.size, path))
        expected = first + time_s.size
    if stop_index is not None and expected != stop_index:
        raise DataError(f"probe segments in {Path(run_dir) / 'probes'} end at sample {expected}, "
                        f"expected {stop_index}")
    return out


class ProbeSampler:
    """Samples the fixed probe nodes and writes raw segments (DESIGN.md, "Solver run directory").

    ``grid`` is the solver's CellGrid (cells of side ≥ 2h + skin, fixed for the run); node cells
    are computed once here.  At most ``segment_samples`` samples are held in memory; the buffer
    is flushed to ``run_dir/probes/seg_{first_index:08d}.npz`` (atomic) when full and on
    :meth:`flush`.  Call :meth:`resume` once before sampling: ``resume(0)`` on a fresh start
    (removes stale segments), ``resume(checkpoint_next_sample_index)`` on a restart.
    """

    def __init__(self, layout: ProbeLayout, grid: CellGrid, smoothing_length_m: float, run_dir,
                 segment_samples: int, wet_threshold: float):
        if grid.dim != layout.dim:
            raise ValueError(f"cell grid is {grid.dim}D but the probe layout is {layout.dim}D")
        if grid.cell_size_m < 2.0 * smoothing_length_m * (1.0 - 1e-12):
            raise ValueError("cell size must be at least the support radius 2h")
        if int(segment_samples) < 1:
            raise ValueError("segment_samples must be >= 1")
        self.layout = layout
        self.nodes_m = np.ascontiguousarray(layout.nodes_m, dtype=np.float64)
        self.grid = grid
        self.smoothing_length_m = float(smoothing_length_m)
        self.wet_threshold = float(wet_threshold)
        self.run_dir = Path(run_dir)
        self.segment_samples = int(segment_samples)
        self.node_cells = node_cell_coordinates(self.nodes_m, grid.origin_m, grid.cell_size_m,
                                                grid.shape)
        self._buffer = np.empty((self.segment_samples, self.nodes_m.shape[0], N_FIELDS),
                                dtype=np.float32)
        self._times = np.empty(self.segment_samples, dtype=np.float64)
        self._count = 0
        self._first = 0
        self._resumed = False

    @property
    def next_index(self) -> int:
        """Index of the next sample to take (= number of samples taken or on disk)."""
        return self._first + self._count

    @property
    def buffered(self) -> int:
        """Samples held in memory, not yet on disk."""
        return self._count

    def sample(self, sample_index: int, time_s: float, positions, velocities, densities, pressures,
               masses, cell_start) -> np.ndarray:
        """Gather one sample at all nodes and append it to the buffer (flushing when full).

        Particle arrays are the solver's fluid arrays in cell-sorted order: positions (N, d),
        velocities (N, d), densities, pressures, masses (N,), cell_start (n_cells + 1,).
        Returns the float32 row written, (n_nodes, 6) [u, v, w, p, rho, alpha] (a view into the
        buffer, valid until the next call).
        """
        if not self._resumed:
            if list_segments(self.run_dir):
                raise DataError(f"{self.run_dir / 'probes'} holds segments: call "
                                f"ProbeSampler.resume(next_sample_index) before sampling")
            self._resumed = True
        if int(sample_index) != self.next_index:
            raise ValueError(f"probe sample {sample_index} out of order: expected {self.next_index}")
        if cell_start.shape[0] != self.grid.n_cells + 1:
            raise ValueError("cell_start does not belong to the sampler's cell grid")
        slot = self._buffer[self._count]
        gather_probe_samples(self.nodes_m, self.node_cells, positions, velocities, densities,
                             pressures, masses, cell_start, self.grid.shape,
                             self.smoothing_length_m, self.wet_threshold, slot)
        self._times[self._count] = float(time_s)
        self._count += 1
        if self._count == self.segment_samples:
            self.flush()
        return slot

    def flush(self) -> Path | None:
        """Write the buffered samples as one segment (atomic); returns its path (None if empty)."""
        if self._count == 0:
            return None
        path = segment_path(self.run_dir, self._first)
        write_segment(path, self._first, self._times[: self._count], self._buffer[: self._count])
        self._first += self._count
        self._count = 0
        return path

    def resume(self, next_sample_index: int) -> None:
        """Prepare to continue at sample ``next_sample_index`` (a checkpoint's value; 0 on a fresh
        start).

        Deletes stray temporaries and every segment with first_index ≥ next_sample_index (they are
        regenerated identically), truncates a segment that straddles the index (atomic rewrite), and
        checks that what remains covers 0 .. next_sample_index − 1 contiguously (DataError
        otherwise).  Unflushed buffered samples are discarded.
        """
        k = int(next_sample_index)
        if k < 0:
            raise ValueError("next_sample_index must be >= 0")
        seg_dir = self.run_dir / "probes"
        if seg_dir.is_dir():
            for p in seg_dir.iterdir():
                if p.name.startswith(".seg_") and ".tmp" in p.name:
                    p.unlink(missing_ok=True)
        n_nodes = self.nodes_m.shape[0]
        for first, path in list_segments(self.run_dir):
            if first >= k:
                path.unlink()
        for first, path in list_segments(self.run_dir):
            _, time_s, _ = read_segment(path, n_nodes, samples=False)
            if first < k < first + time_s.size:
                _, time_s, data = read_segment(path, n_nodes)
                write_segment(path, first, time_s[: k - first], data[: k - first])
        check_segments(self.run_dir, n_nodes, stop_index=k)
        self._first = k
        self._count = 0
        self._resumed = True


# --------------------------------------------------------------------------------------------
# Water level
# --------------------------------------------------------------------------------------------
@njit(cache=True)
def water_level_from_alpha(alpha, z, wet_threshold):
    """Free-surface elevation per column from the kernel completeness (methods.md §10).

    alpha: (n_time, n_col, n_lev), z: (n_col, n_lev) node elevations bottom to top (NaN padding
    above a column's top).  Rule: start at the lowest node; if it is dry (α < α_wet) the column
    is dry → NaN.  Otherwise walk up the contiguous wet stack to the first node k with
    α_k < α_wet and interpolate linearly between nodes k−1 and k:
    z_s = z_{k−1} + (α_wet − α_{k−1}) (z_k − z_{k−1}) / (α_k − α_{k−1}).
    This is the lowest downward-to-dry crossing, i.e. the topmost crossing that has every node
    below it wet (detached splash above an air gap is ignored).  If every node of the column is
    wet the surface is above the measured top → NaN.  Returns (n_time, n_col) float64 elevations
    above the tank floor (DualSPHysics' mass-threshold gauge, α_wet = 0.5).
    """
    nt, ncol, nlev = alpha.shape
    out = np.full((nt, ncol), np.nan)
    for c in range(ncol):
        top = 0
        while top < nlev and not math.isnan(z[c, top]):
            top += 1
        if top == 0:
            continue
        for t in range(nt):
            a0 = alpha[t, c, 0]
            if not a0 >= wet_threshold:
                continue
            for k in range(1, top):
                ak = alpha[t, c, k]
                if not ak >= wet_threshold:
                    if math.isnan(ak):
                        break
                    ap = alpha[t, c, k - 1]
                    out[t, c] = z[c, k - 1] + (wet_threshold - ap) * (z[c, k] - z[c, k - 1]) / (ak - ap)
                    break
    return out


# --------------------------------------------------------------------------------------------
# Extraction to CF netCDF
# --------------------------------------------------------------------------------------------
TIME_UNITS = "seconds since 2000-01-01 00:00:00"
_VAR_ATTRS = {
    "u": {"standard_name": "sea_water_x_velocity", "units": "m s-1",
          "long_name": "cross-shore velocity (x, shoreward positive), Shepard-normalised SPH "
                       "interpolation"},
    "v": {"standard_name": "sea_water_y_velocity", "units": "m s-1",
          "long_name": "longshore velocity (y), Shepard-normalised SPH interpolation"},
    "w": {"standard_name": "upward_sea_water_velocity", "units": "m s-1",
          "long_name": "vertical velocity (z up), Shepard-normalised SPH interpolation"},
    "p": {"standard_name": "sea_water_pressure_due_to_sea_water", "units": "Pa",
          "long_name": "gauge pressure (Tait equation of state, zero at the free surface)"},
    "rho": {"standard_name": "sea_water_density", "units": "kg m-3",
            "long_name": "SPH density (weakly compressible)"},
    "alpha": {"units": "1", "long_name": "kernel completeness alpha = sum_b (m_b/rho_b) W(r_n - r_b, h)",
              "comment": "1 inside the fluid, about 0.5 at the free surface, 0 in air; multiply a "
                         "quantity by alpha to recover the unnormalised sum of seed eq. (4)"},
}


def _column_dataset(cols: ProbeColumns, group: str, dim: int, still_water_level_m: float,
                    time_s: np.ndarray, block: np.ndarray, wet_threshold: float, attrs: dict):
    """xarray Dataset of one column group for the times of one block of samples."""
    import xarray as xr

    valid = cols.node_index >= 0
    eta = water_level_from_alpha(block[..., 5], cols.z_m, wet_threshold) - still_water_level_m
    coords = {
        "time": ("time", time_s, {"standard_name": "time", "long_name": "model time", "axis": "T",
                                  "units": TIME_UNITS, "calendar": "standard",
                                  "units_metadata": "leap_seconds: none",
                                  "comment": "model time: seconds since the wave paddle started; "
                                             "the reference date 2000-01-01 is arbitrary"}),
        "x": ("column", cols.x_m, {"units": "m", "long_name": "cross-shore distance from the "
                                                               "piston's mean position (shoreward +)"}),
        "y": ("column", cols.y_m, {"units": "m", "long_name": "longshore distance from the side "
                                                               "wall y = 0"}),
        "z": (("column", "level"), cols.z_m,
              {"standard_name": "height", "units": "m", "positive": "up", "axis": "Z",
               "long_name": "elevation of the node above the tank floor",
               "comment": "NaN where the column has fewer levels"}),
    }
    data = {
        "bed_elevation": ("column", cols.bed_elevation_m,
                          {"units": "m", "long_name": "bed elevation above the tank floor"}),
        "still_water_depth": ("column", still_water_level_m - cols.bed_elevation_m,
                              {"standard_name": "sea_floor_depth_below_mean_sea_level", "units": "m",
                               "long_name": "still-water depth (mean sea level = still-water level)"}),
        "height_above_bed": (("column", "level"), cols.z_m - cols.bed_elevation_m[:, None],
                             {"units": "m", "long_name": "height of the node above the bed"}),
    }
    if group == "profiles":
        data["station_name"] = ("column", cols.names.astype(object),
                                {"long_name": "profile station name", "cf_role": "timeseries_id"})
    else:
        data["column_id"] = ("column", np.arange(cols.n_columns, dtype=np.int32),
                             {"long_name": "column number", "cf_role": "timeseries_id"})
    names = ["u", "v", "w", "p", "rho", "alpha"] if dim == 3 else ["u", "w", "p", "rho", "alpha"]
    for name in names:
        k = SAMPLE_FIELDS.index(name)
        data[name] = (("time", "column", "level"), block[..., k], dict(_VAR_ATTRS[name]))
    wet = (valid[None] & (block[..., 5] >= wet_threshold)).astype(np.int8)
    data["wet"] = (("time", "column", "level"), wet,
                   {"long_name": "node is wet (alpha >= wet_threshold)",
                    "flag_values": np.array([0, 1], dtype=np.int8),
                    "flag_meanings": "dry wet", "comment": f"wet_threshold = {wet_threshold:g}; also 0 where "
                                                            "the column has no node (z is NaN)"})
    data["eta"] = (("time", "column"), eta.astype(np.float32),
                   {"standard_name": "sea_surface_height_above_mean_sea_level", "units": "m",
                    "long_name": "water level above the still-water level",
                    "comment": _eta_comment(still_water_level_m, wet_threshold)})
    ds = xr.Dataset(data, coords=coords, attrs=attrs)
    ds.attrs["featureType"] = "timeSeriesProfile"
    return ds


def _eta_comment(still_water_level_m: float, wet_threshold: float) -> str:
    return (f"mean sea level is the still-water level SWL = {still_water_level_m:g} m above the "
            f"tank floor; the surface is where the kernel completeness alpha falls below "
            f"{wet_threshold:g} going up the column from the bed (linear interpolation between the "
            f"two nodes), NaN when the lowest node is dry or every node is wet")


def _gauge_dataset(cols: ProbeColumns, still_water_level_m: float, time_s: np.ndarray,
                   alpha: np.ndarray, wet_threshold: float, attrs: dict):
    """xarray Dataset of the gauges (η only) from alpha (n_t, n_gauge, n_lev)."""
    import xarray as xr

    eta = water_level_from_alpha(alpha, cols.z_m, wet_threshold) - still_water_level_m
    coords = {
        "time": ("time", time_s, {"standard_name": "time", "long_name": "model time", "axis": "T",
                                  "units": TIME_UNITS, "calendar": "standard",
                                  "units_metadata": "leap_seconds: none",
                                  "comment": "model time: seconds since the wave paddle started; "
                                             "the reference date 2000-01-01 is arbitrary"}),
        "x": ("gauge", cols.x_m, {"units": "m", "long_name": "cross-shore distance from the "
                                                              "piston's mean position (shoreward +)"}),
        "y": ("gauge", cols.y_m, {"units": "m", "long_name": "longshore distance from the side "
                                                              "wall y = 0"}),
    }
    data = {
        "gauge_id": ("gauge", np.arange(cols.n_columns, dtype=np.int32),
                     {"long_name": "gauge number", "cf_role": "timeseries_id"}),
        "bed_elevation": ("gauge", cols.bed_elevation_m,
                          {"units": "m", "long_name": "bed elevation above the tank floor"}),
        "eta": (("time", "gauge"), eta.astype(np.float32),
                {"standard_name": "sea_surface_height_above_mean_sea_level", "units": "m",
                 "long_name": "water level above the still-water level",
                 "comment": _eta_comment(still_water_level_m, wet_threshold)}),
    }
    ds = xr.Dataset(data, coords=coords, attrs=attrs)
    ds.attrs["featureType"] = "timeSeries"
    return ds


def _encoding(ds, chunk_time: int) -> dict:
    enc = {}
    for name, var in ds.variables.items():
        if name in ("time", "x", "y", "bed_elevation", "still_water_depth", "column_id", "gauge_id"):
            enc[name] = {"_FillValue": None}
        elif name in ("z", "height_above_bed"):
            # auxiliary coordinates with missing values (padded levels): NaN is the declared fill
            enc[name] = {"_FillValue": np.nan}
        elif name == "station_name":
            enc[name] = {"_FillValue": None}
        elif "time" in var.dims:
            chunks = tuple(max(1, min(chunk_time, var.shape[0])) if d == "time" else var.shape[i]
                           for i, d in enumerate(var.dims))
            e = {"zlib": True, "complevel": 4, "shuffle": True, "chunksizes": chunks}
            e["_FillValue"] = None if var.dtype == np.int8 else np.float32(np.nan)
            if var.dtype != np.int8:
                e["dtype"] = "float32"
            enc[name] = e
    return enc


def _append_block(nc, group: str, cols: ProbeColumns, dim: int, still_water_level_m: float,
                  t0: int, time_s: np.ndarray, block: np.ndarray, wet_threshold: float) -> None:
    """Append the samples of one block to an open netCDF4 Dataset along time."""
    t1 = t0 + time_s.size
    nc["time"][t0:t1] = time_s
    eta = water_level_from_alpha(block[..., -1], cols.z_m, wet_threshold) - still_water_level_m
    nc["eta"][t0:t1] = eta.astype(np.float32)
    if group == "gauges":
        return
    names = ["u", "v", "w", "p", "rho", "alpha"] if dim == 3 else ["u", "w", "p", "rho", "alpha"]
    for name in names:
        nc[name][t0:t1] = block[..., SAMPLE_FIELDS.index(name)]
    valid = cols.node_index >= 0
    nc["wet"][t0:t1] = (valid[None] & (block[..., 5] >= wet_threshold)).astype(np.int8)


def _group_block(samples: np.ndarray, cols: ProbeColumns) -> np.ndarray:
    """(n_t, n_col, n_lev, 6) float32 of a group from a segment's (n_t, n_nodes, 6) samples,
    NaN at padded levels."""
    idx = cols.node_index
    block = samples[:, np.where(idx >= 0, idx, 0), :]
    block[:, idx < 0, :] = np.nan
    return block


def extract_probes(run_dir, case_cfg: dict, particle_spacing_m: float, still_water_level_m: float,
                   out_dir, config_hash: str) -> list[Path]:
    """Raw probe segments of a run → CF-1.11 netCDF files (DESIGN.md, "Probe netCDF").

    Reads ``run_dir/layout.npz`` and the segments ``run_dir/probes/seg_*.npz`` (checked to be
    contiguous from sample 0: no gap, no duplicate; a truncated or corrupt segment raises
    DataError naming it), one segment at a time: the first segment creates each file with xarray,
    the others are appended along the unlimited time dimension with netCDF4, so memory holds one
    segment.  Every file is written to a temporary name and renamed when complete.  Returns the
    paths written: grid.nc, transect_x{x:g}.nc, profiles.nc, gauges.nc (2D: grid.nc, gauges.nc).
    """
    import netCDF4

    from .provenance import global_attributes

    run_dir = Path(run_dir)
    out_dir = Path(out_dir)
    layout = ProbeLayout.load(run_dir / "layout.npz")
    dim = int(case_cfg["dimensions"])
    if layout.dim != dim:
        raise DataError(f"{run_dir / 'layout.npz'} is a {layout.dim}D layout but case "
                        f"{case_cfg['name']} is {dim}D")
    if not math.isclose(layout.particle_spacing_m, particle_spacing_m, rel_tol=1e-9):
        raise DataError(f"{run_dir / 'layout.npz'} was built for dx = {layout.particle_spacing_m:g} m, "
                        f"not {particle_spacing_m:g} m")
    if not math.isclose(layout.still_water_level_m, still_water_level_m, rel_tol=0, abs_tol=1e-9):
        raise DataError(f"{run_dir / 'layout.npz'} was built for SWL = {layout.still_water_level_m:g} m, "
                        f"not {still_water_level_m:g} m")
    wet_threshold = float(case_cfg["averaging"]["wet_threshold"])
    segments = check_segments(run_dir, layout.n_nodes)
    if not segments:
        raise DataError(f"no probe segments in {run_dir / 'probes'}")

    files = {}
    for name in probe_file_names(case_cfg):
        if name == "grid.nc":
            files["grid"] = name
        elif name == "gauges.nc":
            files["gauges"] = name
        elif name == "profiles.nc":
            files["profiles"] = name
        else:
            files["transect"] = name
    for g in files:
        if layout.groups[g].n_columns == 0:
            raise DataError(f"probe group {g} of {run_dir / 'layout.npz'} has no columns (all "
                            f"{layout.dropped.get(g, 0)} configured columns are above the top)")

    chunk_time = max(n for _, n, _ in segments)
    with contextlib.ExitStack() as stack:
        # entered first, exited last: every netCDF handle is closed before the renames
        tmps = {g: stack.enter_context(atomic_path(out_dir / name)) for g, name in files.items()}
        handles = {}
        t0 = 0
        for first, _n, path in segments:
            _, time_s, samples = read_segment(path, layout.n_nodes)
            for g, tmp in tmps.items():
                cols = layout.groups[g]
                # gauges need alpha only
                block = _group_block(samples[..., 5:] if g == "gauges" else samples, cols)
                if g not in handles:
                    attrs = global_attributes(
                        f"surfsph fixed Eulerian probes ({g}), case {case_cfg['name']}, "
                        f"dx {particle_spacing_m:g} m", config_hash,
                        particle_spacing_m=particle_spacing_m,
                        comment="Fixed Eulerian probe nodes gathering from SPH fluid particles "
                                "(methods.md section 10; seed section III, eq. 4, "
                                "Shepard-normalised)")
                    attrs.update({"case": str(case_cfg["name"]),
                                  "still_water_level_m": float(still_water_level_m),
                                  "particle_spacing_m": float(particle_spacing_m),
                                  "wet_threshold": wet_threshold, "dimensions": np.int32(dim)})
                    if g == "gauges":
                        ds = _gauge_dataset(cols, still_water_level_m, time_s, block[..., 0],
                                            wet_threshold, attrs)
                    else:
                        ds = _column_dataset(cols, g, dim, still_water_level_m, time_s, block,
                                             wet_threshold, attrs)
                    ds.to_netcdf(tmp, engine="netcdf4", unlimited_dims=["time"],
                                 encoding=_encoding(ds, chunk_time))
                    ds.close()
                    handles[g] = stack.enter_context(netCDF4.Dataset(tmp, "a"))
                    handles[g].set_auto_mask(False)
                else:
                    _append_block(handles[g], g, cols, dim, still_water_level_m, t0, time_s, block,
                                  wet_threshold)
            t0 += time_s.size
    return [out_dir / name for name in files.values()]
