"""PolyMesh: storage, cached topology against known answers, geometry, derivations."""

from __future__ import annotations

import re

import numpy as np
import pytest

from polypat import MeshError, PolyMesh


def grid(nx: int, ny: int) -> PolyMesh:
    """nx * ny unit quads, counter-clockwise seen from +z."""
    x, y = np.meshgrid(np.arange(nx + 1.0), np.arange(ny + 1.0))
    V = np.c_[x.ravel(), y.ravel(), np.zeros(x.size)]
    i = (np.arange(ny)[:, None] * (nx + 1) + np.arange(nx)[None, :]).ravel()
    return PolyMesh(V, np.stack([i, i + 1, i + nx + 2, i + nx + 1], axis=1))


def cube() -> PolyMesh:
    V = np.array([[x, y, z] for z in (0, 1) for y in (0, 1) for x in (0, 1)], float)
    F = [[0, 2, 3, 1], [4, 5, 7, 6], [0, 1, 5, 4], [2, 6, 7, 3], [0, 4, 6, 2], [1, 3, 7, 5]]
    return PolyMesh(V, F)


def test_face_storage_both_ways():
    a = PolyMesh(np.zeros((5, 3)), [[0, 1, 2], [1, 3, 4, 2]])
    b = PolyMesh(np.zeros((5, 3)), face_counts=[3, 4], face_indices=[0, 1, 2, 1, 3, 4, 2])
    assert a.face_counts.tolist() == b.face_counts.tolist() == [3, 4]
    assert a.face_indices.tolist() == b.face_indices.tolist()
    assert a.face_offsets.tolist() == [0, 3, 7]
    assert a.face(1).tolist() == [1, 3, 4, 2]
    assert [f.tolist() for f in a.faces] == [[0, 1, 2], [1, 3, 4, 2]]
    assert a.faces_of_degree(4).tolist() == [[1, 3, 4, 2]]
    assert a.vertices.dtype == np.float64 and not a.vertices.flags.writeable
    assert a.degree_histogram() == {3: 1, 4: 1}
    assert not a.is_uniform and grid(2, 2).is_uniform


def test_callers_arrays_are_copied_not_frozen():
    V, counts, idx = np.zeros((3, 3)), np.array([3]), np.array([0, 1, 2])
    m = PolyMesh(V, face_counts=counts, face_indices=idx)
    assert V.flags.writeable and counts.flags.writeable and idx.flags.writeable
    _ = m.edges
    idx[:] = [2, 1, 0]
    V[0] = 5.0
    assert m.face_indices.tolist() == [0, 1, 2] and m.vertices[0].tolist() == [0, 0, 0]
    F = np.array([[0, 1, 2]])
    PolyMesh(V, F)
    assert V.flags.writeable and F.flags.writeable


@pytest.mark.parametrize(
    "kwargs, message",
    [
        (dict(vertices=np.zeros((3, 2)), faces=[[0, 1, 2]]), "shape"),
        (dict(vertices=np.zeros((3, 3)), face_counts=[3, 3], face_indices=[0, 1, 2]), "sum to 6"),
        (dict(vertices=np.zeros((3, 3))), "no faces"),
        (dict(vertices=np.zeros((3, 3)), faces=[[0, 1, 2]], face_data={"a": [1, 2]}), "expected 1"),
        (dict(vertices=np.zeros((3, 3)), faces=[[0, 1, 2]], vertex_data={"a": [1]}), "expected 3"),
    ],
)
def test_constructor_errors(kwargs, message):
    with pytest.raises(MeshError, match=message):
        PolyMesh(**kwargs)


def test_corner_cycles():
    m = PolyMesh(np.zeros((5, 3)), [[0, 1, 2], [1, 3, 4, 2]])
    assert m.corner_face.tolist() == [0, 0, 0, 1, 1, 1, 1]
    assert m.corner_position.tolist() == [0, 1, 2, 0, 1, 2, 3]
    assert m.next_corner.tolist() == [1, 2, 0, 4, 5, 6, 3]
    assert m.prev_corner.tolist() == [2, 0, 1, 6, 3, 4, 5]
    assert m.halfedge_target.tolist() == [1, 2, 0, 3, 4, 2, 1]


def test_two_quads_topology():
    m = grid(2, 1)  # vertices 0 1 2 / 3 4 5; faces [0 1 4 3], [1 2 5 4]
    assert m.edges.tolist() == [[0, 1], [0, 3], [1, 2], [1, 4], [2, 5], [3, 4], [4, 5]]
    assert m.n_edges == 7 and m.euler_characteristic == 1
    assert m.edge_face_count.tolist() == [1, 1, 1, 2, 1, 1, 1]
    shared = 3  # edge (1, 4)
    assert sorted(m.edge_faces[shared].tolist()) == [0, 1]
    assert m.edge_faces[0].tolist() == [0, -1]
    assert m.face_adjacency.tolist() == [[0, 1]] and m.face_adjacency_edges.tolist() == [shared]
    # halfedge 1 (1 -> 4 in face 0) and halfedge 7 (4 -> 1 in face 1) are twins
    assert m.twin.tolist() == [-1, 7, -1, -1, -1, -1, -1, 1]
    assert m.boundary_edge_mask.sum() == 6 and m.boundary_vertex_mask.all()
    (loop,) = m.boundary_loops
    # the boundary follows the faces' orientation: 0 -> 1 -> 2 -> 5 -> 4 -> 3
    start = int(np.flatnonzero(loop == 0)[0])
    assert np.roll(loop, -start).tolist() == [0, 1, 2, 5, 4, 3]
    assert sorted(m.vertex_neighbors(1).tolist()) == [0, 2, 4]
    assert sorted(m.vertex_faces(4).tolist()) == [0, 1]
    assert m.vertex_degree.tolist() == [2, 3, 2, 2, 3, 2]
    assert m.vertex_face_count.tolist() == [1, 2, 1, 1, 2, 1]


def test_closed_cube():
    m = cube()
    assert (m.n_vertices, m.n_edges, m.n_faces) == (8, 12, 6)
    assert m.euler_characteristic == 2 and m.boundary_loops == [] and m.n_components == 1
    tw = m.twin
    assert np.all(tw >= 0) and np.array_equal(tw[tw], np.arange(m.n_corners))
    assert np.array_equal(m.halfedge_origin[tw], m.halfedge_target)
    assert m.validate().ok and not m.validate().findings
    # outward normals: the centroid of each face minus the cube center points along the normal
    out = m.face_centroids - 0.5
    assert np.allclose(np.sum(out * m.face_normals, axis=1), 0.5)


def test_annulus_has_two_boundary_loops():
    g = grid(3, 3)
    m = g.submesh(np.arange(9) != 4)  # remove the middle quad
    assert m.n_faces == 8 and m.n_vertices == 16
    lengths = sorted(len(lp) for lp in m.boundary_loops)
    assert lengths == [4, 12]
    assert m.euler_characteristic == 0 and m.n_components == 1
    assert m.vertex_data["polypat:source_vertex"].tolist() == list(range(16))
    assert m.face_data["polypat:source_face"].tolist() == [0, 1, 2, 3, 5, 6, 7, 8]


def test_components_and_isolated_vertices():
    V = np.r_[np.eye(3), np.eye(3) + 2, [[9.0, 9, 9]]]
    m = PolyMesh(V, [[0, 1, 2], [3, 4, 5]])
    assert m.n_components == 3  # two triangles and the isolated vertex


def test_geometry():
    m = grid(2, 1)
    assert np.allclose(m.face_areas, 1.0)
    assert np.allclose(m.face_normals, [0, 0, 1])
    assert np.allclose(m.vertex_normals, [0, 0, 1])
    assert np.allclose(m.face_centroids, [[0.5, 0.5, 0], [1.5, 0.5, 0]])
    assert np.allclose(m.edge_lengths, 1.0) and m.mean_edge_length == pytest.approx(1.0)
    assert m.bounds.tolist() == [[0, 0, 0], [2, 1, 0]]
    hexagon = PolyMesh(
        np.c_[np.cos(np.arange(6) * np.pi / 3), np.sin(np.arange(6) * np.pi / 3), np.zeros(6)],
        [list(range(6))],
    )
    assert hexagon.face_areas[0] == pytest.approx(3 * np.sqrt(3) / 2)


def test_face_sum_adds_corner_values_per_face():
    m = PolyMesh(np.zeros((7, 3)), [[0, 1, 2], [0, 2, 3, 4], [4, 5, 6, 1, 3]])
    vals = np.arange(12.0)
    assert m.face_sum(vals).tolist() == [0 + 1 + 2, 3 + 4 + 5 + 6, 7 + 8 + 9 + 10 + 11]
    assert m.face_sum(np.c_[vals, -vals]).tolist() == [[3, -3], [18, -18], [45, -45]]
    with pytest.raises(ValueError, match="12 corner values"):
        m.face_sum(np.zeros(5))


def test_with_vertices_shares_topology_not_geometry():
    m = grid(2, 2)
    _ = m.twin, m.edges, m.boundary_loops, m.face_areas
    moved = m.with_vertices(m.vertices * 2.0)
    assert moved.__dict__["twin"] is m.__dict__["twin"]
    assert moved._edge_build is m._edge_build
    assert np.allclose(moved.face_areas, 4.0) and np.allclose(m.face_areas, 1.0)
    with pytest.raises(MeshError):
        m.with_vertices(np.zeros((3, 3)))


def test_topology_caches_are_the_marked_properties_and_do_not_depend_on_vertices():
    """with_vertices hands on exactly the ``@_topology`` properties, and each equals what the
    moved mesh computes afresh (a geometric property marked by mistake would differ)."""
    from polypat import mesh as mesh_module

    cached = [n for n, v in vars(PolyMesh).items() if isinstance(v, mesh_module.cached_property)]
    assert (
        set(mesh_module._TOPOLOGY_CACHES) < set(cached) and len(mesh_module._TOPOLOGY_CACHES) >= 20
    )
    m = grid(3, 2)
    rng = np.random.default_rng(0)
    moved_vertices = m.vertices + rng.normal(scale=0.3, size=m.vertices.shape)
    for name in mesh_module._TOPOLOGY_CACHES:
        getattr(m, name)
    shared = m.with_vertices(moved_vertices)
    fresh = PolyMesh(moved_vertices, m.faces)
    for name in mesh_module._TOPOLOGY_CACHES:
        assert name in shared.__dict__, name
        _assert_same(shared.__dict__[name], getattr(fresh, name), name)


def _assert_same(a, b, name):
    """Equal values: arrays, sparse matrices, numbers, or tuples / lists of them."""
    if isinstance(a, (tuple, list)):
        assert len(a) == len(b), name
        for x, y in zip(a, b):
            _assert_same(x, y, name)
    else:
        np.testing.assert_array_equal(
            a.toarray() if hasattr(a, "toarray") else a,
            b.toarray() if hasattr(b, "toarray") else b,
            err_msg=name,
        )


def test_flipped_reverses_faces_and_corner_data():
    m = PolyMesh(np.eye(3), [[0, 1, 2]], corner_data={"c": np.array([10, 11, 12])})
    f = m.flipped()
    assert f.face_indices.tolist() == [0, 2, 1]
    assert f.corner_data["c"].tolist() == [10, 12, 11]  # corner data stays with its vertex
    assert np.allclose(f.face_normals, -m.face_normals)
    g = grid(2, 1).flipped([1])
    assert g.face(0).tolist() == [0, 1, 4, 3] and g.face(1).tolist() == [1, 4, 5, 2]


def test_triangulate_and_trimesh():
    m = PolyMesh(
        np.random.default_rng(0).random((9, 3)), [[0, 1, 2], [0, 2, 3, 4], [4, 5, 6, 7, 8, 3]]
    )
    tris, owner = m.triangulate()
    assert len(tris) == 1 + 2 + 4 and owner.tolist() == [0, 1, 1, 2, 2, 2, 2]
    assert tris[1].tolist() == [0, 2, 3] and tris[2].tolist() == [0, 3, 4]
    tm = m.to_trimesh()
    assert tm.faces.shape == (7, 3) and np.array_equal(tm.vertices, m.vertices)
    back = PolyMesh.from_trimesh(tm, name="t")
    assert back.name == "t" and back.n_faces == 7


def test_copy_and_summary():
    m = grid(2, 1).copy(name="g", face_data={"w": [1.0, 2.0]}, metadata={"pattern": "4.4.4.4"})
    s = m.summary()
    assert s["name"] == "g" and (s["vertices"], s["edges"], s["faces"], s["corners"]) == (
        6,
        7,
        2,
        8,
    )
    assert s["face_degrees"] == {"4": 2} and s["euler_characteristic"] == 1
    assert s["boundary_loops"] == {"count": 1, "lengths": [6]} and s["components"] == 1
    assert s["valid"] and s["findings"] == []
    assert s["attributes"]["face"] == {"w": {"dtype": "float64", "shape": [2]}}
    assert s["bounds"] == {"min": [0, 0, 0], "max": [2, 1, 0]}
    assert s["metadata"] == {"pattern": "4.4.4.4"}
    # unused vertices are not pieces of the mesh: counted apart (were one component each)
    g = grid(2, 1)
    stray = PolyMesh(np.r_[g.vertices, [[5.0, 5.0, 0.0], [6.0, 5.0, 0.0]]], g.faces).summary()
    assert stray["components"] == 1 and stray["unused_vertices"] == 2 and s["unused_vertices"] == 0


def test_constructor_checks_shapes_not_index_ranges_as_documented():
    # the docstring had said the constructor checks index ranges; it checks shapes, validate() the rest
    V = [[0, 0, 0], [1, 0, 0], [0, 1, 0]]
    for kwargs, message in (
        ({"vertices": [[0, 0]], "faces": [[0, 1, 2]]}, "vertices must have shape (n, 3)"),
        ({"vertices": V, "face_counts": [3], "face_indices": [0, 1]}, "face_counts sum to 3"),
        ({"vertices": V, "face_counts": [3, -3], "face_indices": []}, "negative face count"),
        (
            {"vertices": V, "faces": [[0, 1, 2]], "face_data": {"x": [1, 2]}},
            "face attribute 'x' has 2 entries, expected 1",
        ),
    ):
        with pytest.raises(MeshError, match=re.escape(message)):
            PolyMesh(**kwargs)
    out_of_range = PolyMesh(V, [[0, 1, 7]])
    assert (
        out_of_range.validate().summary()
        == "face refers to a vertex index that does not exist (face 0)"
    )
    assert "NaN" in PolyMesh([[np.nan, 0, 0], *V[1:]], [[0, 1, 2]]).validate().summary()
