"""yade_scripts.vtk_xml: the .vtp files the scenes write, read back by VTK's own reader (pyvista)."""
import numpy as np
import pytest
import pyvista as pv

from yade_scripts.vtk_xml import polydata_bytes


def test_polygons_and_cell_data_round_trip_at_full_precision(tmp_path):
    pts = np.array([[0.1, 0.2, 0.3], [1 / 3, 0.0, 0.0], [0.0, 2 / 7, 0.0], [0.0, 0.0, np.pi]])
    tris = [[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]]
    f = tmp_path / "t.vtp"
    f.write_bytes(polydata_bytes(pts, polys=tris, cell_data={"id": [7] * 4, "generation": np.array([0, 0, 1, 1]),
                                                             "velocity": np.arange(12.0).reshape(4, 3)}))
    m = pv.read(f)
    np.testing.assert_array_equal(m.points, pts)                 # bit for bit: binary float64
    np.testing.assert_array_equal(m.regular_faces, tris)
    assert m.cell_data["id"].dtype == np.int64 and list(m.cell_data["generation"]) == [0, 0, 1, 1]
    np.testing.assert_array_equal(m.cell_data["velocity"], np.arange(12.0).reshape(4, 3))


def test_spheres_as_vertices_with_point_data(tmp_path):
    f = tmp_path / "s.vtp"
    f.write_bytes(polydata_bytes([[0, 0, 0], [1, 2, 3], [4, 5, 6]], verts=True,
                                 point_data={"radius": [0.1, 0.2, 0.3], "generation": [-1, -1, 2]}))
    m = pv.read(f)
    assert m.n_points == 3 and m.n_verts == 3 and m.n_cells == 3
    assert list(m.point_data["generation"]) == [-1, -1, 2]
    np.testing.assert_array_equal(m.point_data["radius"], [0.1, 0.2, 0.3])


def test_a_field_of_the_wrong_length_is_refused():
    with pytest.raises(ValueError, match="point field 'radius' has 1 values for 2 points"):
        polydata_bytes([[0, 0, 0], [1, 1, 1]], verts=True, point_data={"radius": [0.1]})
