#!/usr/bin/env python3
"""Render a field of an rbcflow run's ParaView files (fields.pvd) to a PNG.

Reads RUN_DIR/fields.pvd, the flow (.vti) of one output time with VTK's
vtkXMLImageDataReader, and every body (.vtp) of that time with
vtkXMLPolyDataReader; draws one panel per requested field (cell data at the
cell centres, um axes, a colour bar in the field's units) with the membrane
and particle outlines over it (the marked node of a cell as a star).

Fields: vorticity (1/s), pressure (Pa, the periodic part, zero mean), u, v,
speed (m/s). A name with ':dev' (e.g. vorticity:dev) draws the field less
its x-average on each row: for a cell in Poiseuille flow, the disturbance
that the cell makes.

Needs Python's vtk (Debian: python3-vtk9), numpy and matplotlib (not needed
by the simulator itself); where another python3 comes first on the PATH, run
it with Debian's: /usr/bin/python3 scripts/render_field.py ...

Example (the README's figure):
  rbcflow run --preset rbc-center-s0.481-kb100 --set time.end_ms=3 \\
      --set output.fields_every_ms=1 --out /tmp/fields-center
  scripts/render_field.py /tmp/fields-center --fields vorticity,vorticity:dev \\
      --center-on 1 --width 30 --out docs/figures/center-vorticity.png
"""
import argparse
import os
import sys
import xml.etree.ElementTree as ET

try:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np
    import vtk
    from vtk.util.numpy_support import vtk_to_numpy
except ImportError as e:
    sys.exit(
        f"{e}: this script needs Python's vtk, numpy and matplotlib (Debian: apt-get install "
        "python3-vtk9 python3-numpy python3-matplotlib, then run it with /usr/bin/python3)"
    )

UNITS = {"vorticity": "1/s", "pressure": "Pa", "u": "m/s", "v": "m/s", "speed": "m/s"}


def read(reader_cls, path):
    r = reader_cls()
    r.SetFileName(path)
    r.Update()
    if r.GetErrorCode() != 0:
        sys.exit(f"VTK could not read {path}")
    return r.GetOutput()


def collection(run_dir):
    """[(time_ms, part, path)] of fields.pvd."""
    root = ET.parse(os.path.join(run_dir, "fields.pvd")).getroot()
    return [
        (float(d.get("timestep")), int(d.get("part")), os.path.join(run_dir, d.get("file")))
        for d in root.find("Collection").findall("DataSet")
    ]


def cell_field(img, name):
    """A cell-data field as an (ny, nx) array (x fastest in the file)."""
    nx, ny = img.GetDimensions()[0] - 1, img.GetDimensions()[1] - 1
    base = name.split(":")[0]
    cd = img.GetCellData()
    if base in ("u", "v", "speed"):
        vel = vtk_to_numpy(cd.GetArray("velocity"))
        if base == "u":
            a = vel[:, 0]
        elif base == "v":
            a = vel[:, 1]
        else:
            a = np.hypot(vel[:, 0], vel[:, 1])
    else:
        arr = cd.GetArray(base)
        if arr is None:
            sys.exit(f"no cell array {base!r} (have velocity, pressure, vorticity)")
        a = vtk_to_numpy(arr)
    a = a.reshape(ny, nx)
    if name.endswith(":dev"):
        a = a - a.mean(axis=1, keepdims=True)
    return a


def main():
    ap = argparse.ArgumentParser(
        description=__doc__.split("\n\n")[0],
        epilog="\n\n".join(__doc__.split("\n\n")[1:]),
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    ap.add_argument("run_dir", help="the run folder (holding fields.pvd)")
    ap.add_argument("--fields", default="vorticity", help="comma-separated panels (default: vorticity)")
    ap.add_argument("--time", type=float, help="output time (ms), the nearest is taken (default: the last)")
    ap.add_argument("--xlim", nargs=2, type=float, metavar=("X0", "X1"), help="x range (um; the box repeats periodically)")
    ap.add_argument("--center-on", type=int, metavar="PART", help="centre the x range on body PART (1: the first body)")
    ap.add_argument("--width", type=float, default=40.0, help="x range (um) with --center-on (default: 40)")
    ap.add_argument("--out", default="field.png", help="PNG to write (default: field.png)")
    ap.add_argument("--dpi", type=int, default=150)
    args = ap.parse_args()

    entries = collection(args.run_dir)
    times = sorted({t for t, _, _ in entries})
    t = times[-1] if args.time is None else min(times, key=lambda x: abs(x - args.time))
    now = [(p, f) for tt, p, f in entries if tt == t]
    flow = [f for p, f in now if p == 0]
    if not flow:
        sys.exit(f"no flow file at t = {t} ms")
    img = read(vtk.vtkXMLImageDataReader, flow[0])
    nx, ny = img.GetDimensions()[0] - 1, img.GetDimensions()[1] - 1
    (x0, y0, _), (hx, hy, _) = img.GetOrigin(), img.GetSpacing()
    extent = [x0, x0 + nx * hx, y0, y0 + ny * hy]
    bodies = []
    for p, f in sorted(now):
        if p == 0:
            continue
        poly = read(vtk.vtkXMLPolyDataReader, f)
        pts = vtk_to_numpy(poly.GetPoints().GetData())
        marked = poly.GetPointData().GetArray("marked")
        m = int(vtk_to_numpy(marked).argmax()) if marked is not None else None
        bodies.append((pts, m))
    period = extent[1] - extent[0]
    if args.center_on is not None:
        if not 1 <= args.center_on <= len(bodies):
            sys.exit(f"--center-on {args.center_on}: the run has {len(bodies)} bodies")
        cx = float(bodies[args.center_on - 1][0][:, 0].mean())
        args.xlim = [cx - args.width / 2, cx + args.width / 2]
    xlim = args.xlim or extent[:2]

    names = [s.strip() for s in args.fields.split(",") if s.strip()]
    xspan = xlim[1] - xlim[0]
    aspect = (extent[3] - extent[2]) / xspan
    width = 10.0
    fig, axes = plt.subplots(
        len(names), 1, figsize=(width, len(names) * (width * 0.8 * aspect + 0.9)), squeeze=False
    )
    for ax, name in zip(axes[:, 0], names):
        a = cell_field(img, name)
        base = name.split(":")[0]
        if base == "vorticity" or name.endswith(":dev") or base in ("pressure", "v"):
            lim = float(np.nanmax(np.abs(a))) or 1.0
            kw = dict(cmap="RdBu_r", vmin=-lim, vmax=lim)
        else:
            kw = dict(cmap="viridis")
        # The box and the bodies repeat along x with the period of the box.
        for k in range(int(np.floor((xlim[0] - extent[0]) / period)), int(np.ceil((xlim[1] - extent[0]) / period))):
            ext = [extent[0] + k * period, extent[1] + k * period, extent[2], extent[3]]
            im = ax.imshow(a, origin="lower", extent=ext, interpolation="nearest", aspect="equal", **kw)
        for pts, m in bodies:
            closed = np.vstack([pts, pts[:1]])
            for k in (-1, 0, 1, 2):
                sx = k * period
                ax.plot(closed[:, 0] + sx, closed[:, 1], "k-", lw=1.2)
                if m is not None:
                    ax.plot(pts[m, 0] + sx, pts[m, 1], "k*", ms=8)
        ax.set_xlim(*xlim)
        ax.set_ylim(extent[2], extent[3])
        ax.set_ylabel("y (um)")
        label = base + (" less its row mean" if name.endswith(":dev") else "")
        ax.set_title(f"{label} at t = {t:g} ms", fontsize=10)
        cb = fig.colorbar(im, ax=ax, fraction=0.025, pad=0.01)
        cb.set_label(UNITS.get(base, ""))
    axes[-1, 0].set_xlabel("x (um)")
    fig.tight_layout()
    fig.savefig(args.out, dpi=args.dpi)
    print(f"wrote {args.out} (t = {t:g} ms, {nx} x {ny} cells, {len(bodies)} bodies)")


if __name__ == "__main__":
    main()
