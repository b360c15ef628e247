"""Draws the steady velocity field of an Euler dump (.vti) as arrows over the volume fraction,
averaged over the periodic (y) axis: the picture of the book's steady-state chapter.

Usage: python3 book/scripts/plot_steady_field.py out/drum_sample/euler/steady_<step>.vti OUT.png
Needs the `vtk` and `matplotlib` packages (pip install vtk matplotlib).
"""
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
import vtk
from vtk.util.numpy_support import vtk_to_numpy

reader = vtk.vtkXMLImageDataReader()
reader.SetFileName(sys.argv[1])
reader.Update()
img = reader.GetOutput()
nx, ny, nz = (d - 1 for d in img.GetDimensions())
ox, oy, oz = img.GetOrigin()
hx, hy, hz = img.GetSpacing()
cd = img.GetCellData()
# Cell arrays are x-fastest: reshape to (z, y, x).
vf = vtk_to_numpy(cd.GetArray("vf")).reshape(nz, ny, nx)
vel = vtk_to_numpy(cd.GetArray("vel")).reshape(nz, ny, nx, 3)
# Average over y, weighting the Favre velocity by the volume fraction.
w = vf.sum(axis=1)
u = np.where(w > 0, (vel[..., 0] * vf).sum(axis=1) / np.maximum(w, 1e-30), 0)
v = np.where(w > 0, (vel[..., 2] * vf).sum(axis=1) / np.maximum(w, 1e-30), 0)
phi = vf.mean(axis=1)
x = (ox + (np.arange(nx) + 0.5) * hx) * 1e3
z = (oz + (np.arange(nz) + 0.5) * hz) * 1e3
X, Z = np.meshgrid(x, z)
fig, ax = plt.subplots(figsize=(6, 5.4))
m = ax.pcolormesh(X, Z, phi, shading="nearest", cmap="Greys", vmin=0, vmax=0.65)
full = phi > 0.05
ax.quiver(X[full], Z[full], u[full], v[full], color="tab:red", scale=3.0, width=0.004)
ax.add_patch(plt.Circle((0, 0), 40, fill=False, color="k"))
ax.set_aspect("equal")
ax.set_xlabel("x (mm)")
ax.set_ylabel("z (mm)")
ax.set_title("Steady state of the drum: volume fraction and velocity")
fig.colorbar(m, ax=ax, label="volume fraction")
fig.tight_layout()
fig.savefig(sys.argv[2], dpi=110)
