"""The drogue's visual mesh is the profile of docs/physics.md §3.1, revolved, and models/drogue.obj is
the generator's output for the thesis drogue."""


import numpy as np
from pydrake.geometry import Mesh

from docksim_drake.report.drogue_mesh import DEFAULT_WALL, DROGUE_OBJ, drogue_obj, drogue_shape
from docksim_drake.physics.geometry import DrogueProfile
from docksim_drake.model.scenario import drogue_profile, load_scenario

PROFILE = DrogueProfile(0.035, 0.030, 0.195, 0.133, 0.86)


def parse(text):
    v, n, f = [], [], []
    for line in text.splitlines():
        head, *rest = line.split() or [""]
        if head == "v":
            v.append([float(x) for x in rest])
        elif head == "vn":
            n.append([float(x) for x in rest])
        elif head == "f":
            f.append([tuple(int(i) - 1 for i in w.split("//")) for w in rest])
    return np.array(v), np.array(n), f


def test_checked_in_mesh_is_the_generated_one():
    assert DROGUE_OBJ.read_text() == drogue_obj(drogue_profile(load_scenario())), (
        "models/drogue.obj is stale: run scripts/generate_drogue_mesh.py"
    )


def test_cavity_vertices_lie_on_the_profile_and_faces_point_outward():
    V, N, F = parse(drogue_obj(PROFILE))
    x, rho = V[:, 0], np.hypot(V[:, 1], V[:, 2])
    assert x.max() == np.float64(PROFILE.depth) and rho.max() <= PROFILE.mouth_radius + DEFAULT_WALL + 1e-6
    inner = [(xi, ri) for xi, ri in zip(x, rho) if 0.0 <= xi <= PROFILE.depth and ri <= PROFILE.cavity_radius(xi) + 1e-6]
    on_wall = [abs(ri - PROFILE.cavity_radius(xi)) < 2e-6 for xi, ri in inner if ri > 1e-9 and xi > 1e-9]
    assert on_wall and all(on_wall)  # Every cavity vertex off the base is on the wall.
    assert np.allclose(np.linalg.norm(N, axis=1), 1.0, atol=1e-5)
    for face in F:
        (a, na), (b, _), (c, _) = face
        geometric = np.cross(V[b] - V[a], V[c] - V[a])
        assert geometric @ N[na] > 0.0  # Counter-clockwise seen along the normal.


def test_mesh_is_watertight():
    V, _, F = parse(drogue_obj(PROFILE))
    key = {tuple(np.round(p, 6)): i for i, p in enumerate(V)}
    edges = {}
    for face in F:
        ids = [key[tuple(np.round(V[v], 6))] for v, _ in face]
        for a, b in zip(ids, ids[1:] + ids[:1]):
            edges[(a, b)] = edges.get((a, b), 0) + 1
    assert all(edges.get((b, a), 0) == count for (a, b), count in edges.items())


def test_shape_uses_the_file_for_the_thesis_drogue_and_memory_otherwise():
    thesis = drogue_profile(load_scenario())
    shape = drogue_shape(thesis)
    assert isinstance(shape, Mesh) and shape.source().is_path() and shape.source().path().name == "drogue.obj"
    other = drogue_shape(thesis._replace(mouth_radius=0.125))
    assert other.source().is_in_memory()
