"""The Drønen (2002) bar / rip-channel bed: one bed function for the scene, the probes and the outputs.

Reconstruction of ../shared/reference/scene-dronen2002.md ("Reconstruction used by the project").
Frame: x cross-shore (shoreward +, 0 at the piston's mean position), y longshore (0 at the bar-side
wall), z up from the flat tank floor; all lengths in m.  With x_bar the bar's seaward edge,
L_b the bar length, x_c = x_bar + L_b the crest line, s the base slope:

* offshore flat        z = 0                                  for x < x_bar
* base slope           z_s(x) = (x − x_bar)·s                 for x_bar ≤ x ≤ x_c (bar and channel)
* trough (flat)        z_t = L_b·s                            for x_c < x ≤ x_c + L_t
* beach                z = z_t + (x − x_c − L_t)·beach_slope, capped at SWL + beach_top_above_swl_m
                       (flat beyond that height: the end of the modelled domain)
* bar                  raised by bar_height · f_x(x) · f_y(y) on 0 ≤ y ≤ bar_width; the channel
                       (bar_width ≤ y ≤ tank_width) stays at z_s.

The bar faces (seaward at x_bar, shoreward at x_c, lateral at y = bar_width) are linear ramps of
slope bar_face_slope (rise/run, relative to the base) centred on the nominal edges, i.e. of width
w = bar_height / bar_face_slope: f(d) = clip(1/2 + d/w, 0, 1) with d the signed distance inside the
nominal edge; f_x = min(f(x − x_bar), f(x_c − x)), f_y = f(bar_width − y) (y < 0 is the mirror image
across the wall, so the bar continues there).  With w = 0 the faces are vertical steps.

Still-water level: SWL = z_c + crest_depth_m, z_c = L_b·s + bar_height the nominal crest elevation
(0.3078 m: SWL = 0.4578 m for test 1A, 0.4078 m for test 3*).  Because the shoreward face is centred
on x_c, the bar top reaches z_s(x) + bar_height only up to x_c − w/2.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from .atomic import atomic_path
from .provenance import global_attributes

#: Order of the parameter vector of :func:`bed_parameters` (indices into it).
PARAMETER_NAMES = (
    "bar_seaward_edge_x_m",   # 0  x_bar
    "crest_x_m",              # 1  x_c = x_bar + bar_length
    "bar_width_m",            # 2
    "bar_height_m",           # 3
    "base_slope",             # 4
    "trough_elevation_m",     # 5  z_t = bar_length * base_slope
    "beach_toe_x_m",          # 6  x_c + trough_length
    "beach_slope",            # 7
    "beach_top_elevation_m",  # 8  SWL + beach_top_above_swl_m
    "face_ramp_width_m",      # 9  bar_height / bar_face_slope
    "still_water_level_m",    # 10 SWL
    "tank_width_m",           # 11
)
P_X_BAR, P_X_CREST, P_BAR_WIDTH, P_BAR_HEIGHT, P_BASE_SLOPE, P_Z_TROUGH, P_X_BEACH, P_BEACH_SLOPE, \
    P_Z_BEACH_TOP, P_RAMP_WIDTH, P_SWL, P_TANK_WIDTH = range(len(PARAMETER_NAMES))


def crest_elevation(case_cfg: dict) -> float:
    """Nominal bar-crest elevation z_c = bar_length·base_slope + bar_height [m] (0.3078 m)."""
    g = case_cfg["geometry"]
    return g["bar_length_m"] * g["base_slope"] + g["bar_height_m"]


def still_water_level(case_cfg: dict) -> float:
    """Still-water level above the tank floor, SWL = z_c + crest_depth_m [m]."""
    return crest_elevation(case_cfg) + case_cfg["crest_depth_m"]


def offshore_depth(case_cfg: dict) -> float:
    """Still-water depth over the offshore flat (floor z = 0), = SWL [m]; sets the piston stroke."""
    return still_water_level(case_cfg)


def trough_elevation(case_cfg: dict) -> float:
    """Elevation of the flat trough, z_t = bar_length·base_slope [m] (0.1778 m)."""
    g = case_cfg["geometry"]
    return g["bar_length_m"] * g["base_slope"]


def beach_toe_x(case_cfg: dict) -> float:
    """Cross-shore position where the beach starts, x_bar + bar_length + trough_length [m] (14.7 m)."""
    g = case_cfg["geometry"]
    return g["bar_seaward_edge_x_m"] + g["bar_length_m"] + g["trough_length_m"]


def domain_x_end(case_cfg: dict) -> float:
    """Where the beach reaches SWL + beach_top_above_swl_m [m]: the shoreward end of the domain.

    x_end = x_toe + (SWL + beach_top_above_swl − z_t) / beach_slope.
    """
    g = case_cfg["geometry"]
    top = still_water_level(case_cfg) + g["beach_top_above_swl_m"]
    return beach_toe_x(case_cfg) + max(top - trough_elevation(case_cfg), 0.0) / g["beach_slope"]


def shoreline_x(case_cfg: dict) -> float:
    """Where the beach crosses still-water level [m] (18.61 m for test 3*)."""
    g = case_cfg["geometry"]
    return beach_toe_x(case_cfg) + (still_water_level(case_cfg) - trough_elevation(case_cfg)) / g["beach_slope"]


def bed_parameters(case_cfg: dict) -> np.ndarray:
    """Pack the bed geometry and SWL of a case into a float64 vector (order: PARAMETER_NAMES)."""
    g = case_cfg["geometry"]
    x_bar = g["bar_seaward_edge_x_m"]
    values = {
        "bar_seaward_edge_x_m": x_bar,
        "crest_x_m": x_bar + g["bar_length_m"],
        "bar_width_m": g["bar_width_m"],
        "bar_height_m": g["bar_height_m"],
        "base_slope": g["base_slope"],
        "trough_elevation_m": trough_elevation(case_cfg),
        "beach_toe_x_m": beach_toe_x(case_cfg),
        "beach_slope": g["beach_slope"],
        "beach_top_elevation_m": still_water_level(case_cfg) + g["beach_top_above_swl_m"],
        "face_ramp_width_m": g["bar_height_m"] / g["bar_face_slope"],
        "still_water_level_m": still_water_level(case_cfg),
        "tank_width_m": g["tank_width_m"],
    }
    return np.array([float(values[k]) for k in PARAMETER_NAMES], dtype=np.float64)


@njit(cache=True)
def _ramp(d, width):
    """Linear ramp factor clip(1/2 + d/width, 0, 1) for signed distance d inside an edge."""
    if width <= 0.0:
        return 1.0 if d >= 0.0 else 0.0
    f = 0.5 + d / width
    if f < 0.0:
        return 0.0
    if f > 1.0:
        return 1.0
    return f


@njit(cache=True)
def bed_elevation(x, y, params):
    """Bed elevation z_b(x, y) above the tank floor [m] (see the module docstring); scalar."""
    x_bar = params[0]
    x_c = params[1]
    z_t = params[5]
    x_toe = params[6]
    if x < x_bar:
        z = 0.0
    elif x <= x_c:
        z = (x - x_bar) * params[4]
    elif x <= x_toe:
        z = z_t
    else:
        z = z_t + (x - x_toe) * params[7]
        if z > params[8]:
            z = params[8]
    w = params[9]
    fx = min(_ramp(x - x_bar, w), _ramp(x_c - x, w))
    if fx > 0.0:
        fy = _ramp(params[2] - y, w)
        z += params[3] * fx * fy
    return z


@njit(cache=True)
def _bed_elevation_flat(x, y, params):
    out = np.empty(x.size, dtype=np.float64)
    for i in range(x.size):
        out[i] = bed_elevation(x[i], y[i], params)
    return out


def bed_elevation_grid(x, y, params) -> np.ndarray:
    """Vectorised :func:`bed_elevation` over broadcast arrays x, y [m]; returns z_b with their shape.

    ``bed_elevation_grid(x[None, :], y[:, None], p)`` gives a (y, x) plan-view grid.
    """
    xb, yb = np.broadcast_arrays(np.asarray(x, dtype=np.float64), np.asarray(y, dtype=np.float64))
    flat = _bed_elevation_flat(np.ascontiguousarray(xb).ravel(), np.ascontiguousarray(yb).ravel(),
                               np.asarray(params, dtype=np.float64))
    return flat.reshape(xb.shape)


def output_grid(case_cfg: dict) -> tuple[np.ndarray, np.ndarray]:
    """The (x, y) axes of bathymetry.nc [m]: spacing bathymetry_output_spacing_m from 0 to the
    domain end (x) and across the tank (y, walls included)."""
    g = case_cfg["geometry"]
    dx = g["bathymetry_output_spacing_m"]
    nx = int(math.floor(domain_x_end(case_cfg) / dx + 1e-9)) + 1
    ny = int(math.floor(g["tank_width_m"] / dx + 1e-9)) + 1
    return np.arange(nx) * dx, np.arange(ny) * dx


def bathymetry_dataset(case_cfg: dict, config_hash: str):
    """The CF-1.11 xarray Dataset of bed elevation and still-water depth on the output grid."""
    import xarray as xr

    params = bed_parameters(case_cfg)
    swl = still_water_level(case_cfg)
    x, y = output_grid(case_cfg)
    z_b = bed_elevation_grid(x[None, :], y[:, None], params)
    ds = xr.Dataset(
        {
            "bed_elevation": (("y", "x"), z_b, {
                "long_name": "height of the bed above the tank floor",
                "standard_name": "height",
                "units": "m",
                "positive": "up",
                "comment": "z = 0 is the flat floor of the flume offshore of the bar",
            }),
            "still_water_depth": (("y", "x"), swl - z_b, {
                "long_name": "still-water depth",
                "standard_name": "sea_floor_depth_below_mean_sea_level",
                "units": "m",
                "comment": "still-water level minus bed elevation (mean sea level is the still-water "
                           "level); negative values mean the bed is dry (above still water)",
            }),
        },
        coords={
            "x": ("x", x, {"long_name": "cross-shore distance from the piston's mean position, "
                                        "positive shoreward", "units": "m"}),
            "y": ("y", y, {"long_name": "longshore distance from the bar-side wall", "units": "m"}),
        },
    )
    attrs = global_attributes(f"Bathymetry of surfsph case {case_cfg['name']} (Droenen 2002 bar and "
                              f"rip channel)", config_hash,
                              comment="bed reconstructed from the seed's description; see "
                                      "scene-dronen2002.md and config geometry")
    attrs.update({
        "case": case_cfg["name"],
        "still_water_level_m": f"{swl:.6g}",
        "crest_elevation_m": f"{crest_elevation(case_cfg):.6g}",
        "domain_x_end_m": f"{domain_x_end(case_cfg):.6g}",
    })
    if case_cfg.get("dimensions") == 2 and case_cfg.get("line_y_m") is not None:
        attrs["line_y_m"] = f"{case_cfg['line_y_m']:g}"
        attrs["comment"] += f"; 2D case: the model uses the x-z section at y = {case_cfg['line_y_m']:g} m"
    ds.attrs.update(attrs)
    return ds


def write_bathymetry(case_cfg: dict, nc_path, png_path, config_hash: str) -> None:
    """Write bathymetry.nc (CF-1.11) and the plan-view + sections figure, each atomically."""
    ds = bathymetry_dataset(case_cfg, config_hash)
    encoding = {v: {"zlib": True, "complevel": 4, "shuffle": True} for v in ds.data_vars}
    encoding.update({c: {"_FillValue": None} for c in ds.coords})
    with atomic_path(nc_path) as tmp:
        ds.to_netcdf(tmp, engine="netcdf4", encoding=encoding)
    with atomic_path(png_path) as tmp:
        plot_bathymetry(ds, case_cfg, tmp)


def plot_bathymetry(ds, case_cfg: dict, path) -> None:
    """Plan view of the still-water depth with bed contours and the bar/channel outline, and
    cross-shore sections through the bar and channel centrelines with SWL (cf. seed Figs 2-3)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    g = case_cfg["geometry"]
    swl = still_water_level(case_cfg)
    params = bed_parameters(case_cfg)
    x = ds["x"].values
    y = ds["y"].values
    depth = ds["still_water_depth"].values
    x_bar, x_c = g["bar_seaward_edge_x_m"], g["bar_seaward_edge_x_m"] + g["bar_length_m"]
    y_bar = 0.5 * g["bar_width_m"]
    y_channel = 0.5 * (g["bar_width_m"] + g["tank_width_m"])

    fig, axes = plt.subplots(3, 1, figsize=(10, 9), gridspec_kw={"height_ratios": [1.4, 1, 1]},
                             constrained_layout=True)
    ax = axes[0]
    wet = np.where(depth > 0, depth, np.nan)
    mesh = ax.pcolormesh(x, y, wet, shading="auto", cmap="viridis_r")
    fig.colorbar(mesh, ax=ax, label="still-water depth (m)")
    cs = ax.contour(x, y, ds["bed_elevation"].values, levels=np.arange(0.05, swl + 0.3, 0.05),
                    colors="k", linewidths=0.5)
    ax.clabel(cs, fmt="%.2f", fontsize=6)
    ax.contour(x, y, depth, levels=[0.0], colors="tab:red", linewidths=1.2)
    ax.plot([x_bar, x_c, x_c, x_bar, x_bar], [0, 0, g["bar_width_m"], g["bar_width_m"], 0],
            "w--", lw=1, label="bar (nominal edges)")
    ax.plot([x_bar, x_c], [g["bar_width_m"]] * 2, "w--", lw=1)
    ax.text(0.5 * (x_bar + x_c), y_bar, "bar", color="w", ha="center", va="center")
    ax.text(0.5 * (x_bar + x_c), y_channel, "rip channel", color="w", ha="center", va="center")
    ax.set_xlim(x[0], x[-1])
    ax.set_ylim(y[0], y[-1])
    ax.set_aspect("equal")
    ax.set_xlabel("x, cross-shore from piston (m)")
    ax.set_ylabel("y (m)")
    ax.set_title(f"Case {case_cfg['name']}: still-water depth (red: shoreline), SWL = {swl:.4f} m")
    xs = np.linspace(x[0], x[-1], 2000)
    for ax, y0, label in ((axes[1], y_bar, "bar"), (axes[2], y_channel, "channel")):
        zb = bed_elevation_grid(xs, np.full_like(xs, y0), params)
        ax.fill_between(xs, zb, swl, where=zb < swl, color="tab:blue", alpha=0.25, lw=0)
        ax.plot(xs, zb, "k", lw=1.2, label="bed")
        ax.axhline(swl, color="tab:blue", lw=1, ls="--", label=f"SWL {swl:.4f} m")
        ax.set_xlim(xs[0], xs[-1])
        ax.set_ylim(0, swl + g["beach_top_above_swl_m"] + 0.05)
        ax.set_xlabel("x (m)")
        ax.set_ylabel("z above tank floor (m)")
        ax.set_title(f"Cross-shore section through the {label} (y = {y0:g} m)")
        ax.legend(loc="upper left", fontsize=8)
    fig.savefig(path, format="png", dpi=120)
    plt.close(fig)
