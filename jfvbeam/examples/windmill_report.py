"""Plots and data files of a windmill case (the command ``jfvbeam windmill``)."""

from __future__ import annotations

import os
import time

import numpy as np

from .windmill import run_case

__all__ = ["write_report", "plot_windmill"]


def plot_windmill(out, title=""):
    """Figures (dict name -> matplotlib Figure) of the paper's Figs. 5-11 quantities."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    t = out["time"]

    def two_rows(rows, height, heading):
        """Two stacked time plots; ``rows``: ((ylabel, [(label, values), ...]), x2)."""
        fig, ax = plt.subplots(2, 1, figsize=(7, height), sharex=True)
        for a, (ylabel, curves) in zip(ax, rows):
            for lab, y in curves:
                a.plot(t, y, label=lab)
            a.set_ylabel(ylabel)
            a.legend(fontsize=8, ncol=3)
            a.grid(alpha=0.3)
        ax[1].set_xlabel("time [s]")
        ax[0].set_title(heading)
        return fig

    figs = {}
    figs["tower_forces"] = two_rows(
        (("force [kN]", [(f"F{c}", out["tower_force"][:, k] / 1e3) for k, c in enumerate("xyz")]),
         ("moment [kN m]", [(f"M{c}", out["tower_moment"][:, k] / 1e3) for k, c in enumerate("xyz")])),
        6, f"{title}: tower internal forces at 0.792 m (global frame)")
    fig, ax = plt.subplots(figsize=(5, 5))
    ax.plot(out["hub_path"][:, 0] * 1e3, out["hub_path"][:, 1] * 1e3, lw=0.6)
    ax.set_xlabel("hub y [mm]")
    ax.set_ylabel("hub z [mm]")
    ax.set_aspect("equal", "datalim")
    ax.set_title(f"{title}: hub path in the rotor plane")
    ax.grid(alpha=0.3)
    figs["hub_path"] = fig
    fig, ax = plt.subplots(figsize=(7, 3))
    ax.plot(t, out["hub_speed"])
    ax.set_xlabel("time [s]")
    ax.set_ylabel("hub speed [rad/s]")
    ax.grid(alpha=0.3)
    ax.set_title(f"{title}: rotor speed")
    figs["hub_speed"] = fig
    nb = out["flap"].shape[1]
    figs["blade_angles"] = two_rows(
        (("flap [deg]", [(f"blade {k + 1}", np.rad2deg(out["flap"][:, k])) for k in range(nb)]),
         ("lag [deg]", [(f"blade {k + 1}", np.rad2deg(out["lag"][:, k])) for k in range(nb)])),
        5, f"{title}: blade angles")
    return figs


def _columns(out):
    cols = {"time_s": out["time"]}
    for k, lab in enumerate("xyz"):
        cols[f"tower_F{lab}_N"] = out["tower_force"][:, k]
    for k, lab in enumerate("xyz"):
        cols[f"tower_M{lab}_Nm"] = out["tower_moment"][:, k]
    cols["hub_y_m"], cols["hub_z_m"] = out["hub_path"][:, 0], out["hub_path"][:, 1]
    cols["hub_speed_rad_s"] = out["hub_speed"]
    for k in range(out["flap"].shape[1]):
        cols[f"flap_{k + 1}_rad"] = out["flap"][:, k]
        cols[f"lag_{k + 1}_rad"] = out["lag"][:, k]
    return cols


def write_report(case, blades, folder, dt=0.005, rho_inf=0.6, t_end=None, collective_deg=2.0, progress=True,
                 vtk_every=0, inflow="none"):
    """Run ``case``, write PNG / CSV / NetCDF (and with ``vtk_every > 0`` ParaView) files
    into ``folder``; return summary lines, the last one ``growth rate: <value> 1/s``."""
    t0 = time.perf_counter()
    out, g, sim, info = run_case(case, blades, dt=dt, rho_inf=rho_inf, t_end=t_end, collective_deg=collective_deg,
                                 progress=progress, inflow=inflow)
    wall = time.perf_counter() - t0
    name = f"windmill_{case}_{blades}"
    cols = _columns(out)
    with open(os.path.join(folder, name + ".csv"), "w") as fh:
        fh.write(",".join(cols) + "\n")
        np.savetxt(fh, np.column_stack(list(cols.values())), delimiter=",", fmt="%.10g")
    written = [name + ".csv"]
    notes = []
    try:  # NetCDF through xarray + h5netcdf (the "io" extra, part of "dev")
        import h5py  # noqa: F401  (h5netcdf's writer)
        import xarray as xr
    except ImportError as e:
        notes.append(f"NetCDF not written ({e.name} missing: pip install \"jfvbeam[io]\")")
    else:
        from ..export import to_netcdf

        ds = xr.Dataset({k: ("time", v) for k, v in cols.items() if k != "time_s"}, coords={"time": out["time"]})
        ds.attrs.update({k: str(v) for k, v in info.items()})
        ds.to_netcdf(os.path.join(folder, name + ".nc"), engine="h5netcdf")
        to_netcdf(sim, os.path.join(folder, name + "_full.nc"))  # every node, beam and joint, MBDyn names
        written += [name + ".nc", name + "_full.nc"]
    if vtk_every:
        from ..export import to_vtk

        pvd = to_vtk(sim, os.path.join(folder, "vtk"), every=int(vtk_every), name=name)
        written.append(os.path.relpath(pvd, folder))
    import matplotlib.pyplot as plt

    for key, fig in plot_windmill(out, f"{case}, {blades} blades").items():
        fig.tight_layout()
        fig.savefig(os.path.join(folder, f"{name}_{key}.png"), dpi=110)
        plt.close(fig)
        written.append(f"{name}_{key}.png")
    lines = [f"windmill case {case}, {blades} blades, dt = {dt} s, rho_inf = {rho_inf}: {info['status']} up to "
             f"t = {info['t_reached']:.3f} s ({wall:.1f} s wall, compile included)"]
    if "aero_torque" in info:
        lines.append(f"aerodynamic torque at 20 m/s, 20 rad/s, collective {collective_deg} deg: "
                     f"{info['aero_torque']:.0f} N m (thrust {info['thrust']:.0f} N); the generator resists with it")
        if "induced" in info:
            lines.append(f"momentum-theory inflow: {info['induced']:.4f} m/s (axial induction {info['induction']:.4f})")
    lines.append(f"hub speed: start {out['hub_speed'][0]:.3f}, end {out['hub_speed'][-1]:.3f} rad/s; dominant in-plane "
                 f"frequency {2 * np.pi * g.frequency:.3f} rad/s")
    lines.append(f"wrote {len(written)} files to {folder}: {', '.join(written)}")
    lines += notes
    lines.append(f"growth rate: {g.rate:.6g} 1/s")
    return lines
