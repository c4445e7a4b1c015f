"""USD history frames of a mesh far from the origin keep their position (the local-origin offset).

test_io_usd.py's history test uses a mesh at the origin, where a frame that forgets the mesh's
translate op still reads back right; here the mesh sits 1e5 m away.
"""

import numpy as np
import pytest

import polypat
from polypat import PolyMesh


@pytest.mark.parametrize("up_axis", ["Z", "Y"])
def test_history_frames_far_from_the_origin(tmp_path, up_axis):
    from pxr import Usd, UsdGeom

    far = np.array([1.0e5, -2.5e5, 3.0e3])
    m = PolyMesh(
        np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0.1]]) + far, [[0, 1, 2, 3]], name="far"
    )
    frames = [m.vertices + [0.01 * k, 0, 0.2 * k] for k in range(3)]
    path = tmp_path / "far.usda"
    polypat.save(path, m, history=frames, up_axis=up_axis)
    for k, V in enumerate(frames):
        back = polypat.load(path, time=k).vertices
        assert np.abs(back - V).max() < 1e-9, k
    # what any USD tool sees: world-space points of each time sample, float32 relative to the
    # mesh's translate, so within float32 rounding of the small local coordinates (not of 1e5)
    stage = Usd.Stage.Open(str(path))
    prim = next(p for p in stage.Traverse() if p.IsA(UsdGeom.Mesh))
    mesh = UsdGeom.Mesh(prim)
    for k, V in enumerate(frames):
        local = np.array(mesh.GetPointsAttr().Get(k), dtype=float)
        xf = np.array(UsdGeom.Xformable(prim).ComputeLocalToWorldTransform(k))
        world = local @ xf[:3, :3] + xf[3, :3]
        if up_axis == "Y":  # polypat writes Y-up as (x, z, -y)
            world = np.c_[world[:, 0], -world[:, 2], world[:, 1]]
        assert np.abs(world - V).max() < 1e-3, k
