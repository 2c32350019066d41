"""Meshes of every factory at ordinary and extreme parameters.

Round meshes are checked against the exact volume (Particle.volume) within
the polygon error bound 8/n^2; rectangular meshes against an independent
exact volume, by inclusion-exclusion over their convex pieces, and against
a b L where every joint is mitred.
"""

import numpy as np
import pytest
from scipy.optimize import linprog
from scipy.spatial import ConvexHull, HalfspaceIntersection

from meshstaple.errors import InputError
from meshstaple.mesh import build_mesh, mesh_volume_error, rectangle_pieces, resting_frame
from meshstaple.particle import backbone, barbed_staple, sphere, staple, star, zshape


def designs(section):
    """Designs of every factory, including the extreme parameters."""
    out = {
        "staple": staple(section=section),
        "staple-angle0": staple(angle=0.0, section=section),
        "staple-angle0.5": staple(angle=0.5, section=section),
        "staple-angle179.9": staple(angle=179.9, section=section),
        "staple-angle180": staple(angle=180.0, section=section),
        "staple-leg1e-3": staple(leg=1e-3, section=section),
        "staple-leg3": staple(leg=3.0, section=section),
        "staple-d1e-4": staple(diameter=1e-4, section=section),
        "staple-d0.3": staple(diameter=0.3, section=section),
        "staple-d0.3-leg1e-3": staple(diameter=0.3, leg=1e-3, section=section),
        "staple-twist90": staple(twist=90.0, section=section),
        "staple-twist180": staple(twist=180.0, section=section),
        "staple-twist360": staple(twist=360.0, section=section),
        "staple-angle0.5-leg3-twist180": staple(angle=0.5, leg=3.0, twist=180.0, section=section),
        "staple-angle5-leg3-twist180": staple(angle=5.0, leg=3.0, twist=180.0, section=section),
        "zshape": zshape(section=section),
        "zshape-angle0.5": zshape(angle=0.5, section=section),
        "zshape-angle180-d0.3": zshape(angle=180.0, diameter=0.3, section=section),
        "zshape-leg3-twist90": zshape(leg=3.0, twist=90.0, section=section),
        "barbed": barbed_staple(section=section),
        "barbed-angle0.5-leg1e-3": barbed_staple(angle=0.5, leg=1e-3, section=section),
        "barbed-mid-d0.3-twist180": barbed_staple(barb_position=0.5, diameter=0.3, twist=180.0, section=section),
        "star1": star(1, section=section),
        "star2": star(2, section=section),
        "star3": star(3, section=section),
        "star5-d0.3": star(5, diameter=0.3, section=section),
        "star4-spatial": star(4, layout="spatial", section=section),
        "star6-spatial": star(6, layout="spatial", section=section),
        "star7-spatial-d1e-4": star(7, layout="spatial", diameter=1e-4, section=section),
        "backbone-loop": backbone([[0, 0, 0], [1, 0, 0], [0.5, 0.8, 0]], [[0, 1], [1, 2], [2, 0]], section=section),
        "backbone-zero-edge": backbone([[0, 0, 0], [1, 0, 0], [1, 0, 0], [1, 1, 0]], [[0, 1], [1, 2], [2, 3]],
                                       section=section),
    }
    if section == "round":
        out.update({"backbone-node": backbone([[0, 0, 0]]), "sphere": sphere(), "sphere-small": sphere(1e-3)})
    return out


ROUND = designs("round")
SQUARE = designs("square")



def check_closed(mesh):
    assert mesh.is_watertight
    assert mesh.is_winding_consistent
    assert mesh.is_volume
    assert mesh.volume > 0


# -- round sections -----------------------------------------------------------


@pytest.mark.parametrize("segments", [32, 64])
@pytest.mark.parametrize("name", ROUND)
def test_round_mesh_is_closed_and_within_polygon_error(name, segments):
    particle = ROUND[name]
    mesh = build_mesh(particle, segments)
    check_closed(mesh)
    error = mesh.volume / particle.volume - 1.0
    # inscribed: a lower bound, short of the exact volume by at most 8 / n^2
    assert -8.0 / segments**2 <= error <= 1e-6


@pytest.mark.parametrize("name", ["staple", "staple-d0.3-leg1e-3", "barbed", "star6-spatial"])
def test_round_mesh_is_inscribed_in_body_frame(name):
    particle = ROUND[name]
    mesh = build_mesh(particle, 16)
    r = 0.5 * particle.thickness
    a, b = particle.body_segments[:, 0], particle.body_segments[:, 1]
    t = np.clip(np.einsum("vmk,mk->vm", mesh.vertices[:, None] - a, b - a) / ((b - a) ** 2).sum(axis=1), 0.0, 1.0)
    nearest = a + t[..., None] * (b - a)
    dist = np.linalg.norm(mesh.vertices[:, None] - nearest, axis=2).min(axis=1)
    slack = 1e-8 * particle.bounding_radius  # manifold3d's boolean tolerance
    assert dist.max() <= r + slack
    assert dist.max() >= r - slack


def test_round_error_converges_at_second_order():
    particle = ROUND["staple"]
    errors = {n: mesh_volume_error(particle, n) for n in (16, 32, 64)}
    for n, e in errors.items():
        assert -7.0 < e * n * n < -6.0
    assert errors[32] / errors[64] == pytest.approx(4.0, rel=0.05)


def test_single_node_is_a_ball():
    mesh = build_mesh(sphere(2.0), 32)
    check_closed(mesh)
    assert np.allclose(mesh.bounds, [[-1, -1, -1], [1, 1, 1]], atol=1e-12)


def test_zero_length_edge_is_skipped():
    p = ROUND["backbone-zero-edge"]
    check_closed(build_mesh(p, 16))
    assert mesh_volume_error(p, 32) > -8.0 / 32**2


def test_mesh_volume_error_needs_round_backbone():
    with pytest.raises(ValueError, match="round"):
        mesh_volume_error(SQUARE["staple"])


@pytest.mark.parametrize("segments", [2, 0, 3.5, True])
def test_bad_segments(segments):
    with pytest.raises(InputError, match="mesh.segments"):
        build_mesh(ROUND["staple"], segments)


# -- rectangular sections -----------------------------------------------------


def union_volume(pieces, thickness):
    """Exact volume of a union of convex polytopes by inclusion-exclusion.

    Intersections are halfspace intersections about their Chebyshev centre;
    one whose inscribed ball is thinner than 1e-9 of the thickness counts as
    empty (it has no volume to 1e-9 relative), and so do its supersets.
    """
    planes = [ConvexHull(p).equations for p in pieces]

    def volume(subset):
        eqs = np.concatenate([planes[i] for i in subset])
        norms = np.linalg.norm(eqs[:, :3], axis=1, keepdims=True)
        res = linprog([0, 0, 0, -1], A_ub=np.hstack([eqs[:, :3], norms]), b_ub=-eqs[:, 3],
                      bounds=[(None, None)] * 3 + [(0, None)], method="highs")
        if res.status != 0 or res.x[3] <= 1e-9 * thickness:
            return 0.0
        return ConvexHull(HalfspaceIntersection(eqs, res.x[:3]).intersections).volume

    total = 0.0
    frontier = [((i,), volume((i,))) for i in range(len(pieces))]
    while frontier:
        grown = []
        for subset, v in frontier:
            if v == 0.0:
                continue
            total += v if len(subset) % 2 else -v
            grown += [(subset + (j,), None) for j in range(subset[-1] + 1, len(pieces))]
        frontier = [(s, volume(s)) for s, _ in grown]
    return total


MITRED = ["staple", "staple-angle179.9", "staple-angle180", "staple-leg3", "staple-d1e-4", "staple-twist360",
          "zshape", "barbed", "star2", "backbone-loop"]


@pytest.mark.parametrize("name", list(SQUARE))
def test_square_mesh_is_closed_and_exact(name):
    particle = SQUARE[name]
    mesh = build_mesh(particle)
    check_closed(mesh)
    exact = union_volume(rectangle_pieces(particle), particle.thickness)
    assert mesh.volume == pytest.approx(exact, rel=1e-9)
    assert particle.volume == pytest.approx(exact, rel=1e-9)


@pytest.mark.parametrize("name", MITRED)
def test_mitred_sweep_volume_is_area_times_length(name):
    particle = SQUARE[name]
    assert len(rectangle_pieces(particle)) == len(particle.edges)
    assert build_mesh(particle).volume == pytest.approx(particle.thickness**2 * particle.length, rel=1e-9)


def test_mitred_rectangle_section():
    particle = staple(angle=60.0, section=("rectangle", (0.02, 0.06)))
    assert build_mesh(particle).volume == pytest.approx(0.02 * 0.06 * particle.length, rel=1e-9)


def test_mitre_lies_on_bisector_plane():
    """The right-angled joint keeps its outer corner (a wrong plane notches it)."""
    particle = SQUARE["staple"]
    h = 0.5 * particle.thickness
    corner = np.array([-0.5 - h, -h, h]) - particle.centroid
    assert np.linalg.norm(build_mesh(particle).vertices - corner, axis=1).min() < 1e-12


def test_mitre_limit_rule():
    sharp = staple(angle=20.0, section="square")  # 1 / sin(10 deg) = 5.76
    assert len(rectangle_pieces(sharp)) == 3 + 2
    assert len(rectangle_pieces(sharp, mitre_limit=6.0)) == 3
    assert build_mesh(sharp, mitre_limit=6.0).volume == pytest.approx(sharp.thickness**2 * sharp.length, rel=1e-9)


def test_setback_longer_than_edge_bevels():
    short = staple(leg=0.01, angle=60.0, section="square")  # setback 0.0175 cot(30 deg) > 0.01
    assert len(rectangle_pieces(short, mitre_limit=100.0)) == 3 + 2


def test_branch_gets_hull_joint():
    assert len(rectangle_pieces(SQUARE["star3"])) == 3 + 1


def test_rectangle_needs_an_edge():
    with pytest.raises(InputError, match="particle.cross_section"):
        build_mesh(backbone([[0, 0, 0]], section="square"))


@pytest.mark.parametrize("limit", [0.5, float("nan"), "4"])
def test_bad_mitre_limit(limit):
    with pytest.raises(InputError, match="mesh.mitre_limit"):
        build_mesh(SQUARE["staple"], mitre_limit=limit)


def test_inclusion_exclusion_of_cubes():
    """Inclusion-exclusion itself: two unit cubes overlapping by half."""
    cube = np.array([[x, y, z] for x in (0, 1) for y in (0, 1) for z in (0, 1)], dtype=float)
    assert union_volume([cube, cube + [0.5, 0, 0]], 1.0) == pytest.approx(1.5, rel=1e-12)
    assert union_volume([cube, cube + [0.5, 0, 0], cube + [0.25, 0.5, 0]], 1.0) == pytest.approx(2.0, rel=1e-12)


# -- resting frame --------------------------------------------------------------


def test_resting_frame_of_a_turned_box():
    import trimesh

    box = trimesh.creation.box(extents=[0.5, 4.0, 2.0])
    box.apply_transform(trimesh.transformations.random_rotation_matrix(np.random.default_rng(3).random(3)))
    rotation, extents = resting_frame(box)
    assert np.allclose(rotation @ rotation.T, np.eye(3)) and np.linalg.det(rotation) == pytest.approx(1.0)
    assert np.allclose(extents, [4.0, 2.0, 0.5])


def test_resting_frame_of_a_flat_staple():
    particle = ROUND["staple"]
    extents = resting_frame(build_mesh(particle, 32))[1]
    assert extents[2] == pytest.approx(particle.thickness, rel=1e-9)  # the polygons have a vertex on top
    assert extents[0] == pytest.approx(1.0 + particle.thickness, rel=1e-9)


@pytest.mark.parametrize("scale", [1e-6, 1e6])
def test_mesh_volume_error_is_scale_invariant(scale):
    # meshes are built at unit size and scaled back: manifold3d's absolute
    # tolerances must not change the geometry at micro or mega scales
    p = staple()
    assert mesh_volume_error(p.scaled(scale), 32) == pytest.approx(mesh_volume_error(p, 32), rel=1e-6)
    square = staple(section="square")
    assert build_mesh(square.scaled(scale)).volume == pytest.approx(square.volume * scale**3, rel=1e-9)
