"""Reads every dataset of a ParaView collection (.pvd) with VTK's own XML readers and prints,
as JSON, for each file: particle dumps (.vtu, or .pvtu over pieces) the point count, points and point-data arrays;
Euler dumps (.vti) the dimensions, origin, spacing and cell-data arrays (full precision).

Usage: python3 tests/vtk_read.py COLLECTION.pvd. Exit code 3 when the `vtk` package is absent.
"""
import json
import os
import sys
import xml.etree.ElementTree as ET

try:
    import vtk
    from vtk.util.numpy_support import vtk_to_numpy
except ImportError as e:  # the caller skips the test with this reason
    print(f"python vtk package not available: {e}", file=sys.stderr)
    sys.exit(3)

pvd = sys.argv[1]
base = os.path.dirname(pvd)
out = []
for ds in ET.parse(pvd).getroot().iter("DataSet"):
    path = os.path.join(base, ds.get("file"))
    if path.endswith(".vti"):
        reader = vtk.vtkXMLImageDataReader()
        reader.SetFileName(path)
        reader.Update()
        img = reader.GetOutput()
        cd = img.GetCellData()
        arrays = {}
        for k in range(cd.GetNumberOfArrays()):
            a = cd.GetArray(k)
            arrays[a.GetName()] = vtk_to_numpy(a).reshape(-1).tolist()
        out.append({
            "file": ds.get("file"),
            "time": float(ds.get("timestep")),
            "dims": list(img.GetDimensions()),
            "origin": list(img.GetOrigin()),
            "spacing": list(img.GetSpacing()),
            "cells": img.GetNumberOfCells(),
            "arrays": arrays,
        })
        continue
    # A decomposed run's dump: a .pvtu over one piece per process.
    if path.endswith(".pvtu"):
        reader = vtk.vtkXMLPUnstructuredGridReader()
    else:
        reader = vtk.vtkXMLUnstructuredGridReader()
    reader.SetFileName(path)
    reader.Update()
    grid = reader.GetOutput()
    pd = grid.GetPointData()
    arrays = {}
    for k in range(pd.GetNumberOfArrays()):
        a = pd.GetArray(k)
        arrays[a.GetName()] = vtk_to_numpy(a).reshape(-1).tolist()
    out.append({
        "file": ds.get("file"),
        "time": float(ds.get("timestep")),
        "points": grid.GetNumberOfPoints(),
        "cells": grid.GetNumberOfCells(),
        "xyz": vtk_to_numpy(grid.GetPoints().GetData()).reshape(-1).tolist() if grid.GetNumberOfPoints() else [],
        "arrays": arrays,
    })
json.dump(out, sys.stdout)
