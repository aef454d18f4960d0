#!/usr/bin/env python3
"""Read a run's ParaView field files with VTK's own readers and measure them.

Usage: vtk_read.py RUN_DIR [--poiseuille U_MAX_M_S HEIGHT_UM]

Reads RUN_DIR/fields.pvd (as XML), every file it lists (vtkXMLImageDataReader,
vtkXMLPolyDataReader), RUN_DIR/profile.csv and RUN_DIR/shapes.csv, and prints
one JSON object of what it found and measured; tests/vtk.rs asserts on it.
Exits non-zero when the vtk module is missing or a file cannot be read.
"""

import argparse
import csv
import json
import math
import os
import sys
import xml.etree.ElementTree as ET

import numpy

import vtk  # a missing module must fail loudly: no fallback
from vtk.util.numpy_support import vtk_to_numpy


def arrays(data):
    """Name -> (tuples, components, numpy values) of a vtkDataSetAttributes."""
    out = {}
    for k in range(data.GetNumberOfArrays()):
        a = data.GetArray(k)
        out[a.GetName()] = (a.GetNumberOfTuples(), a.GetNumberOfComponents(), vtk_to_numpy(a))
    return out


def field_values(ds):
    fd = ds.GetFieldData()
    return {fd.GetArray(k).GetName(): fd.GetArray(k).GetValue(0) for k in range(fd.GetNumberOfArrays())}


def read(reader_cls, path):
    if not os.path.exists(path):
        sys.exit(f"missing file {path}")
    r = reader_cls()
    r.SetFileName(path)
    r.Update()
    if r.GetErrorCode() != 0:
        sys.exit(f"VTK could not read {path}")
    return r.GetOutput()


def finite(values):
    return bool(all(math.isfinite(float(x)) for x in values.ravel()))


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("run_dir")
    ap.add_argument("--poiseuille", nargs=2, type=float, metavar=("U_MAX_M_S", "HEIGHT_UM"))
    args = ap.parse_args()
    root = args.run_dir
    out = {"vtk_version": vtk.vtkVersion.GetVTKVersion()}

    tree = ET.parse(os.path.join(root, "fields.pvd"))
    sets = tree.getroot().find("Collection").findall("DataSet")
    entries = [(float(d.get("timestep")), int(d.get("part")), d.get("file")) for d in sets]
    times = sorted({t for t, _, _ in entries})
    out["pvd_times_ms"] = times
    out["pvd_parts"] = sorted({p for _, p, _ in entries})
    out["pvd_entries"] = len(entries)

    flows = []
    bodies = {}
    for t, part, name in entries:
        path = os.path.join(root, name)
        if name.endswith(".vti"):
            img = read(vtk.vtkXMLImageDataReader, path)
            flows.append((t, img))
        else:
            poly = read(vtk.vtkXMLPolyDataReader, path)
            body = os.path.basename(name).rsplit("_", 1)[0]
            bodies.setdefault(body, []).append((t, poly))

    # The flow: names, sizes, finiteness of every file; the last one measured.
    out["flow_files"] = len(flows)
    all_finite = True
    for t, img in flows:
        cd = arrays(img.GetCellData())
        for name, (n, c, v) in cd.items():
            all_finite &= finite(v)
        fv = field_values(img)
        if abs(fv["TimeValue"] - t) > 1e-9:
            sys.exit(f"TimeValue {fv['TimeValue']} differs from the collection's {t}")
    out["flow_finite"] = all_finite
    t_last, img = flows[-1]
    dims = img.GetDimensions()
    nx, ny = dims[0] - 1, dims[1] - 1
    cd = arrays(img.GetCellData())
    out["nx"], out["ny"] = nx, ny
    out["cells"] = img.GetNumberOfCells()
    out["spacing_um"] = img.GetSpacing()[0]
    out["origin_um"] = list(img.GetOrigin())
    out["cell_arrays"] = {k: [n, c] for k, (n, c, _) in cd.items()}
    out["field_data"] = field_values(img)
    u = cd["velocity"][2][:, 0].reshape(ny, nx)
    w = cd["vorticity"][2].reshape(ny, nx)
    p = cd["pressure"][2]
    out["pressure_mean"] = float(p.mean())
    out["pressure_range"] = [float(p.min()), float(p.max())]

    # x-averaged u of the last .vti against profile.csv (same time: the end).
    with open(os.path.join(root, "profile.csv")) as f:
        prof = [float(r["u_m_s"]) for r in csv.DictReader(f)]
    umean = u.mean(axis=1)
    out["profile_rows"] = len(prof)
    out["profile_max_abs_diff"] = max(abs(a - b) for a, b in zip(umean, prof)) if len(prof) == ny else None
    out["profile_max"] = max(abs(x) for x in prof)

    if args.poiseuille:
        umax, height = args.poiseuille
        h = img.GetSpacing()[1]
        worst = 0.0
        for j in range(ny):
            y = (j + 0.5) * h
            exact = -(4.0 * umax / height**2) * (height - 2.0 * y) * 1e6  # 1/s (y, H in um)
            worst = max(worst, float(abs(w[j] - exact).max()))
        out["vorticity_max_abs_err"] = worst
        out["vorticity_scale"] = 4.0 * umax / (height * 1e-6)

    # Bodies: the last file of each against the last rows of shapes.csv.
    shapes = {}
    if os.path.exists(os.path.join(root, "shapes.csv")):
        with open(os.path.join(root, "shapes.csv")) as f:
            for r in csv.DictReader(f):
                rows = shapes.setdefault(r["body"], {}).setdefault(float(r["time_ms"]), [])
                rows.append((float(r["x_um"]), float(r["y_um"])))
    out["bodies"] = {}
    for body, files in sorted(bodies.items()):
        t, poly = files[-1]
        pd = arrays(poly.GetPointData())
        pts = vtk_to_numpy(poly.GetPoints().GetData())
        fv = field_values(poly)
        b = {
            "files": len(files),
            "points": poly.GetNumberOfPoints(),
            "lines": poly.GetNumberOfLines(),
            "line_points": poly.GetCell(0).GetNumberOfPoints(),
            "line_closed": poly.GetCell(0).GetPointId(0) == poly.GetCell(0).GetPointId(poly.GetCell(0).GetNumberOfPoints() - 1),
            "point_arrays": {k: [n, c] for k, (n, c, _) in pd.items()},
            "finite": finite(pts) and all(finite(v) for _, _, v in pd.values()),
            "field_data": fv,
            "time_ms": t,
        }
        if "marked" in pd:
            m = pd["marked"][2]
            b["marked_sum"] = int(m.sum())
            b["marked_at"] = int(m.argmax())
        if "node_index" in pd:
            b["node_index_ok"] = bool((pd["node_index"][2] == numpy.arange(len(pts))).all())
        if "force" in pd:
            b["force_max"] = float(abs(pd["force"][2]).max())
        rows = shapes.get(body, {}).get(t)
        if rows is not None:
            shift = fv.get("unwrap_shift_um", 0.0)
            b["shapes_rows"] = len(rows)
            if len(rows) == len(pts):
                b["shapes_max_abs_diff_um"] = max(
                    max(abs(pts[k][0] + shift - x), abs(pts[k][1] - y)) for k, (x, y) in enumerate(rows)
                )
        out["bodies"][body] = b
    print(json.dumps(out))


if __name__ == "__main__":
    main()
