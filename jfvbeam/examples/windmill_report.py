"""Plots and data files of a windmill case (the command ``jfvbeam windmill``)."""

from __future__ import annotations

import os
import time

import numpy as np

from .windmill import run_case

__all__ = ["write_report", "plot_windmill"]


def plot_windmill(out, sim, ids, title=""):
    """Figures (dict name -> matplotlib Figure) of the paper's Figs. 5-11 quantities, drawn
    with :mod:`jfvbeam.plotting`: ``tower_forces`` (first evaluation point of the first tower
    element, global frame), ``hub_path`` (rotor plane), ``hub_speed``, ``blade_angles``;
    ``out`` from :func:`~jfvbeam.examples.windmill.windmill_outputs`."""
    import matplotlib.pyplot as plt

    from .. import plotting

    figs = {
        "tower_forces": plotting.section_history(sim, ids["tower_beam"], 0, "global",
                                                 title=f"{title}\ntower internal forces at 0.792 m (global frame)"),
        "hub_path": plotting.hub_path(sim, ids["hub"], axes=(1, 2)),
        "hub_speed": plotting.time_history(sim, ids["hub"], "angular_velocity", components=(0,)),
    }
    figs["hub_path"].axes[0].set_title(f"{title}\nhub path in the rotor plane")
    figs["hub_speed"].axes[0].set(title=f"{title}\nrotor speed (hub angular velocity about the shaft, x)")
    fig, ax = plt.subplots(2, 1, figsize=(7, 5), sharex=True)
    nb = out["flap"].shape[1]
    for a, key in zip(ax, ("flap", "lag")):
        for k in range(nb):
            a.plot(out["time"], np.rad2deg(out[key][:, k]), label=f"blade {k + 1}")
        a.set_ylabel(f"{key} [deg]")
        a.legend(fontsize=8, ncol=3)
        a.grid(alpha=0.3)
    ax[1].set_xlabel("time [s]")
    ax[0].set_title(f"{title}\nblade angles")
    figs["blade_angles"] = fig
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
        ds.attrs.update({k: str(v) for k, v in info.items() if k != "ids"})
        ds.to_netcdf(os.path.join(folder, name + ".nc"), engine="h5netcdf")
        to_netcdf(sim, os.path.join(folder, name + "_full.nc"))  # every node, beam and joint, MBDyn names
        written += [name + ".nc", name + "_full.nc"]
    if vtk_every:
        from ..export import to_vtk

        pvd = to_vtk(sim, os.path.join(folder, "vtk"), every=int(vtk_every), name=name)
        written.append(os.path.relpath(pvd, folder))
    import matplotlib.pyplot as plt

    for key, fig in plot_windmill(out, sim, info["ids"], f"{case}, {blades} blades").items():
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
