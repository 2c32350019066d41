"""Readings of Eqs. 5-7 offered as model options (issue 10): known answers for each.

Monte Carlo assertions use fixed seeds and state their tolerance in standard
errors (Z); hand-built poses have exact answers.
"""

import math
import subprocess
import sys

import numpy as np
import pytest

from meshstaple._kernels import sampling as ks
from meshstaple._kernels import tbt as kt
from meshstaple.engine.backend import net_crossings
from meshstaple.errors import InputError
from meshstaple.model.montecarlo import Budget
from meshstaple.model.tbt import bounce, engaged, fibonacci_directions, placement_centre, throw
from meshstaple.particle import Particle, backbone, sphere, staple
from meshstaple.particle.particle import CrossSection
from tests.base_reading import base_model

Z = 3.0
# Two standard staples linked like a chain (see test_model_tbt.py): staple 2 stands in the plane
# x = 0.4, its crown through net 1 at (0.4, 0.125, 0) and crown 1 through its net.
LINKED_R = np.array([[0.0, 0.0, 1.0], [0.0, -1.0, 0.0], [1.0, 0.0, 0.0]])
LINKED_T = np.array([0.4, 0.0, 0.0])
TOWARD_FAR_LEG = np.array([[1.0, 0.0, 0.0]])
TOWARD_NEAR_LEG = np.array([[-1.0, 0.0, 0.0]])


def budget(n, chunk=4096):
    return Budget(samples=n, chunk=chunk)


# -- Eq. 6 as printed: placement weighting ---------------------------------------------------------


def test_placement_weighting_keeps_p_v_and_draws_directors_uniformly_in_omega_v():
    # two unit spheres at distance 1.5: Omega_v is the cone of half-angle asin(1/1.5) about the centre line
    p = sphere(1.0)
    r = 1.5
    a = base_model().run(p, r, seed=4, budget=budget(20000), outputs=("p_v",))
    b = base_model(weighting="placement").run(p, r, seed=4, budget=budget(20000), outputs=("p_v", "p_e"))
    assert a.probabilities["p_v"] == b.probabilities["p_v"]
    assert b.undirected == 0.0
    pl = base_model(weighting="placement").placements(p, r, seed=4, chunk=4096, count=3000,
                                                             outputs=("p_e",))
    d = pl.detail
    assert (d["hit"] == 1.0).all()
    cos = np.array([-(pl.vector(k, "u") @ pl.pose(k)[1]) / r for k in range(len(d["hit"]))])
    cos_cone = math.sqrt(1 - 1 / r**2)
    assert cos.min() >= cos_cone - 1e-12
    # uniform in the cone: the cosine is uniform on [cos_cone, 1]
    mean, se = (1 + cos_cone) / 2, (1 - cos_cone) / math.sqrt(12 * len(cos))
    assert abs(cos.mean() - mean) < Z * se


def test_placement_weighting_is_the_mean_of_omega_e_over_omega_v():
    """p_e = p_v (1/N) sum_i Omega_e,i / Omega_v,i, with the ratio of each placement from 1024 directions."""
    p = staple(angle=60)
    r_ex = 0.37
    model = base_model(weighting="placement")
    pl = model.placements(p, r_ex, seed=9, chunk=4096, count=250, outputs=("p_e",))
    d = pl.detail
    accepted = np.flatnonzero(d["accepted"] == 1.0)
    lattice = fibonacci_directions(1024)
    ratios = []
    for k in accepted:
        rot, x = pl.pose(k)
        s = throw(p, rot, x, lattice)
        hits = np.flatnonzero(np.isfinite(s))
        if len(hits) == 0:
            ratios.append(0.0)
            continue
        poses = x + s[hits, None] * lattice[hits]
        eng = net_crossings(p, p, np.repeat(rot[None], len(hits), axis=0), poses).engaged
        ratios.append(eng.mean())
    ratios = np.array(ratios)
    sampled = d["engaged"][accepted]
    # the sampled director engages with probability Omega_e/Omega_v of its placement
    se = math.sqrt(np.sum(ratios * (1 - ratios))) / len(ratios)
    assert abs(sampled.mean() - ratios.mean()) < Z * se + 2e-3


def test_placement_and_throw_weighting_differ_where_omega_v_varies():
    p = staple(angle=40, leg=0.6)
    a = base_model().run(p, 0.37, seed=2, budget=budget(40000)).probabilities
    b = base_model(weighting="placement").run(p, 0.37, seed=2, budget=budget(40000)).probabilities
    assert a["p_v"] == b["p_v"]
    for key in ("p_e", "p_t"):
        assert math.isfinite(b[key].value) and b[key].stderr > 0
    # p_t = p_e p_et under both weightings (Eq. 8)
    assert b["p_t"].value == pytest.approx(b["p_e"].value * b["p_et"].value, rel=1e-12)


def test_placement_weighting_with_a_direction_set_estimates_the_same_eq6():
    """K = 4 throws per placement and separate director draws: the same Eq. 6 as K = 1, within errors."""
    p = staple(angle=60)
    one = base_model(weighting="placement").run(p, 0.37, seed=12, budget=budget(60000)).probabilities
    many = base_model(weighting="placement", directions=4).run(p, 0.37, seed=13,
                                                                      budget=budget(30000)).probabilities
    throw4 = base_model(directions=4).run(p, 0.37, seed=13, budget=budget(30000)).probabilities
    assert many["p_v"] == throw4["p_v"]
    for key in ("p_v", "p_e", "p_et", "p_t"):
        assert abs(one[key].value - many[key].value) < Z * math.hypot(one[key].stderr, many[key].stderr), key


# -- crossing: the branch as a solid wire --------------------------------------------------------


def ring(side=1.0, d=0.035):
    """A square loop in z = 0 with its interior as one net."""
    h = side / 2
    nodes = [[-h, -h, 0], [h, -h, 0], [h, h, 0], [-h, h, 0]]
    return backbone(nodes, [[0, 1], [1, 2], [2, 3], [3, 0]], [[0, 1, 2, 3]], diameter=d)


def needle(length=1.0, d=0.035):
    return Particle(np.array([[0, 0, -length / 2], [0, 0, length / 2]]), np.array([[0, 1]]), CrossSection.round(d),
                    kind="rod")


@pytest.mark.parametrize("x, centreline, surface", [
    (0.0, True, True),      # through the middle
    (0.49, True, True),     # just inside the edge
    (0.51, False, True),    # outside, but the wire (r = 0.0175) touches the net's edge
    (0.52, False, False),   # clear by 0.0025
])
def test_needle_through_a_ring_net(x, centreline, surface):
    loop = ring()
    pose = np.array([[x, 0.0, 0.0]])
    rot = np.eye(3)[None]
    cen = net_crossings(loop, needle(), rot, pose)
    sur = net_crossings(loop, needle(), rot, pose, crossing="surface")
    assert cen.forward.tolist() == [centreline]
    assert sur.forward.tolist() == [surface]
    assert not cen.backward.any() and not sur.backward.any()  # the needle has no net


@pytest.mark.parametrize("height, touches", [(0.017, True), (0.018, False), (-0.017, True)])
def test_wire_touching_a_net_edge(height, touches):
    # a needle lying parallel to the ring's edge y = 0.5, just above or below the net's plane at the edge
    loop = ring()
    lay = np.array([[0.0, 0.0, 1.0], [0.0, 1.0, 0.0], [-1.0, 0.0, 0.0]])  # needle along world x
    pose = np.array([[0.0, 0.5, height]])
    res = net_crossings(loop, needle(), lay[None], pose, crossing="surface")
    assert res.forward.tolist() == [touches]
    assert not net_crossings(loop, needle(), lay[None], pose).forward.any()


def test_wire_lying_in_the_net_plane():
    loop = ring()
    lay = np.array([[0.0, 0.0, 1.0], [0.0, 1.0, 0.0], [-1.0, 0.0, 0.0]])  # needle along world x, in z = 0
    pose = np.array([[0.0, 0.1, 0.0]])
    assert not net_crossings(loop, needle(), lay[None], pose).forward.any()  # centreline: measure zero, never
    assert net_crossings(loop, needle(), lay[None], pose, crossing="surface").forward.tolist() == [True]


def test_surface_crossing_engages_more_and_runs_the_model():
    assert engaged(staple(), LINKED_R, LINKED_T, crossing="surface")
    p = staple(angle=60)
    a = base_model().run(p, 0.37, seed=3, budget=budget(30000)).probabilities
    b = base_model(crossing="surface").run(p, 0.37, seed=3, budget=budget(30000)).probabilities
    assert a["p_v"] == b["p_v"]
    # a solid branch crosses whenever its centreline does: on the same throws, never fewer engagements
    assert b["p_e"].value >= a["p_e"].value
    assert math.isfinite(b["p_et"].value)


def test_surface_crossing_bounces_on_the_hand_built_interlock():
    p = staple()
    dirs = np.array([[1.0, 0, 0], [0, -1.0, 0], [0, 0, 1.0], [0, 1.0, 0]])
    assert bounce(p, LINKED_R, LINKED_T, dirs, crossing="surface").tolist() == [True, True, True, False]


# -- trap rules -----------------------------------------------------------------------------------


def test_wedged_and_sector_on_the_hand_built_interlock():
    p = staple()
    near = LINKED_T * -1  # staple 2 at x = -0.4: its crown crosses net 1 near the corner (-0.5, -0.125)
    for rule in ("blocked", "wedged", "sector", "corner"):
        assert bounce(p, LINKED_R, near, TOWARD_NEAR_LEG, trap=rule).tolist() == [True], rule
    # toward the far leg: blocked by it, but it does not bound the nearest corner, and the
    # crossing point leaves that corner's half of the net on the way
    assert bounce(p, LINKED_R, near, TOWARD_FAR_LEG, trap="blocked").tolist() == [True]
    for rule in ("wedged", "sector", "corner"):
        assert bounce(p, LINKED_R, near, TOWARD_FAR_LEG, trap=rule).tolist() == [False], rule


def test_wedged_and_sector_on_the_original_interlock():
    p = staple()
    dirs = np.array([[1.0, 0, 0], [0, -1.0, 0], [0, 0, 1.0], [0, 1.0, 0]])
    # into leg 1 and into crown 1 (both bound the corner at x = 0.5), sliding along crown 2
    # until its leg hits crown 1; out through the open side: free
    assert bounce(p, LINKED_R, LINKED_T, dirs, trap="wedged").tolist() == [True, True, True, False]
    assert bounce(p, LINKED_R, LINKED_T, dirs, trap="sector").tolist() == [True, True, True, False]


@pytest.mark.parametrize("trap", ["wedged", "sector"])
def test_new_traps_are_subsets_of_blocked(trap):
    p = staple(angle=60)
    a = base_model().run(p, 0.37, seed=5, budget=budget(30000)).probabilities
    b = base_model(trap=trap).run(p, 0.37, seed=5, budget=budget(30000)).probabilities
    assert a["p_e"] == b["p_e"]
    assert 0 < b["p_et"].value <= a["p_et"].value


# -- bounce in a cone about the contact normal ---------------------------------------------------


@pytest.mark.parametrize("cone", [0.0, 30.0, 90.0])
def test_normal_cone_bounces_lie_in_the_cone(cone):
    p = staple(angle=60)
    pl = base_model(bounce="normal_cone", bounce_cone=cone).placements(p, 0.37, seed=2, count=4096)
    d = pl.detail
    rows = np.flatnonzero(d["engaged"] == 1.0)
    assert len(rows) > 300
    cos = np.array([pl.vector(k, "b") @ pl.vector(k, "n") for k in rows])
    c = math.cos(math.radians(cone))
    assert cos.min() >= c - 1e-12
    if cone > 0:
        mean, se = (1 + c) / 2, (1 - c) / math.sqrt(12 * len(cos))
        assert abs(cos.mean() - mean) < Z * se


def test_normal_cone_of_90_degrees_is_the_hemisphere():
    p = staple(angle=60)
    a = base_model().run(p, 0.37, seed=6, budget=budget(60000)).probabilities["p_et"]
    b = base_model(bounce="normal_cone", bounce_cone=90).run(p, 0.37, seed=7,
                                                                   budget=budget(60000)).probabilities["p_et"]
    assert abs(a.value - b.value) < Z * math.hypot(a.stderr, b.stderr)


# -- sampling hypotheses: Euler angles, polar placement --------------------------------------------


def test_euler_rotations_are_uniform_in_the_angles_not_haar():
    key = ks.chunk_key(3, 0)
    n = 40000
    bases = np.eye(3)[None].copy()
    euler = ks.rotations(key, n, 3, 0, ks.EULER, bases)
    haar = ks.rotations(key, n, 3, 0, ks.ISOTROPIC, bases)
    for rot in (euler, haar):
        assert np.abs(np.einsum("nji,njk->nik", rot, rot) - np.eye(3)).max() < 1e-14
        assert np.abs(np.linalg.det(rot) - 1).max() < 1e-14
    # R_22 = cos(beta): with beta uniform in [0, pi], E[cos^2] = 1/2; Haar gives 1/3
    for rot, exact in ((euler, 0.5), (haar, 1 / 3)):
        c2 = rot[:, 2, 2] ** 2
        assert abs(c2.mean() - exact) < Z * c2.std() / math.sqrt(n)
    # exact angles: beta = pi / 2 about y, alpha = gamma = 0
    out = np.empty((3, 3))
    ks.relative_rotation(ks.EULER, 0.0, 0.5, 0.0, bases, out, np.empty((3, 3)))
    np.testing.assert_allclose(out, [[0, 0, 1], [0, 1, 0], [-1, 0, 0]], atol=1e-15)


def test_euler_orientation_runs_the_model():
    p = staple(angle=60)
    a = base_model().run(p, 0.37, seed=8, budget=budget(20000)).probabilities
    b = base_model(orientation="euler").run(p, 0.37, seed=8, budget=budget(20000)).probabilities
    assert a["p_v"] != b["p_v"] and all(math.isfinite(e.value) for e in b.values())


def test_polar_placement():
    # spheres see every direction alike: p_v keeps its closed form under either placement
    exact = 0.5 * (1.0 - math.sqrt(1.0 - (1.0 / 1.5) ** 2))
    res = base_model(placement="polar").run(sphere(1.0), 1.5, seed=3, budget=budget(100000),
                                                   outputs=("p_v",))
    assert abs(res.probabilities["p_v"].z(exact)) < Z
    # the placement points: z = cos(pi u), E[z^2] = 1/2 (area-uniform: 1/3)
    for mode, e2 in (("polar", 0.5), ("area", 1 / 3)):
        pl = base_model(placement=mode).placements(sphere(1.0), 1.5, seed=3, count=4096, outputs=("p_v",))
        z = pl.detail["z"] / 1.5
        assert np.allclose(np.sqrt(pl.detail["x"] ** 2 + pl.detail["y"] ** 2 + pl.detail["z"] ** 2), 1.5)
        assert abs((z**2).mean() - e2) < Z * (z**2).std() / math.sqrt(len(z))


# -- throw limit ---------------------------------------------------------------------------------


@pytest.mark.parametrize("distance, limit", [(1.5, 0.7), (3.0, 2.5)])
def test_throw_limit_known_answer(distance, limit):
    # two unit spheres at D; a throw counts only if contact comes within L: the entry distance
    # D cos(psi) - sqrt(1 - D^2 sin^2 psi) grows with psi, so the hit cone narrows to
    # cos(psi_L) = (D^2 + L^2 - 1) / (2 D L) for D - 1 <= L <= sqrt(D^2 - 1)
    d = distance
    exact = 0.5 * (1 - (d * d + limit * limit - 1) / (2 * d * limit))
    pair, smp, director, b, t = base_model().kernel_arguments(sphere(1.0), d, ("p_v",))
    smp = smp._replace(throw_limit=limit)
    hits = [kt.tbt_samples(pair, smp, director, b, t, ks.chunk_key(3, c, 2), 25000)[:, kt.COLUMNS.index("hit")]
            for c in range(4)]
    hits = np.concatenate(hits)
    assert abs(hits.mean() - exact) < Z * hits.std() / math.sqrt(len(hits))
    assert throw(sphere(1.0), np.eye(3), [d, 0, 0], [[-1, 0, 0]], limit=d - 1.5)[0] == math.inf
    assert throw(sphere(1.0), np.eye(3), [d, 0, 0], [[-1, 0, 0]], limit=d)[0] == pytest.approx(d - 1, rel=1e-12)


def test_throw_limit_r_ex():
    # spheres: every contact comes within sqrt(D^2 - 1) < D = R_ex, the limit never binds
    a = base_model().run(sphere(1.0), 1.5, seed=3, budget=budget(20000), outputs=("p_v",))
    b = base_model(throw_limit="r_ex").run(sphere(1.0), 1.5, seed=3, budget=budget(20000), outputs=("p_v",))
    assert a.probabilities == b.probabilities
    assert base_model(throw_limit="r_ex").kernel_arguments(sphere(1.0), 1.5)[1].throw_limit == 1.5
    # a staple at R_ex below its size: some contacts lie beyond R_ex; the same throws, fewer hits
    p = staple(angle=60)
    c = base_model().run(p, 0.37, seed=3, budget=budget(20000)).probabilities
    d = base_model(throw_limit="r_ex").run(p, 0.37, seed=3, budget=budget(20000)).probabilities
    assert d["p_v"].value < c["p_v"].value - Z * c["p_v"].stderr


# -- placement centres ------------------------------------------------------------------------------


def test_placement_centres_of_the_standard_staple():
    p = staple()  # centroid at y = 0.125 above the crown
    np.testing.assert_allclose(placement_centre(p, "centroid"), [0, 0, 0], atol=1e-15)
    np.testing.assert_allclose(placement_centre(p, "crown"), [0, -0.125, 0], atol=1e-15)
    np.testing.assert_allclose(placement_centre(p, "vertex_mean"), [0, 0.125, 0], atol=1e-15)
    np.testing.assert_allclose(placement_centre(p, "box"), [0, 0.125, 0], atol=1e-15)
    with pytest.raises(InputError, match="model.placement_centre"):
        placement_centre(sphere(1.0), "crown")


@pytest.mark.parametrize("centre", ["crown", "vertex_mean"])
def test_placement_sphere_joins_the_chosen_centres(centre):
    p = staple(angle=60, twist=40)
    c = placement_centre(p, centre)
    pl = base_model(placement_centre=centre).placements(p, 0.37, seed=1, count=500, outputs=("p_v",))
    for k in range(0, len(pl.detail["x"]), 7):
        rot, x = pl.pose(k)
        assert np.linalg.norm(rot @ c + x - c) == pytest.approx(0.37, rel=1e-12)
    # a symmetric rod: all centres coincide, and so do the estimates
    rod = staple(angle=180)
    a = base_model().run(rod, 0.5, seed=4, budget=budget(8192)).probabilities
    b = base_model(placement_centre=centre).run(rod, 0.5, seed=4, budget=budget(8192)).probabilities
    assert a["p_v"].value == pytest.approx(b["p_v"].value, abs=1e-12)


# -- bad input -------------------------------------------------------------------------------------


@pytest.mark.parametrize("key, value", [
    ("weighting", "placements"), ("crossing", "solid"), ("trap", "wedge"), ("bounce", "normal"),
    ("orientation", "euler_zyz"), ("placement", "uniform"), ("throw_limit", "1.0"), ("placement_centre", "tip"),
])
def test_bad_reading_options_exit_2_naming_the_key(key, value, tmp_path):
    with pytest.raises(InputError, match=f"model.{key}"):
        base_model(**{key: value})
    proc = subprocess.run([sys.executable, "-m", "meshstaple.cli", "run", "configs/standard_staple.yaml", "--set",
                           f"model.{key}={value}"], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2
    assert f"model.{key}" in proc.stderr and "Traceback" not in proc.stderr
    assert len(proc.stderr.strip().splitlines()) == 1


# -- every option through the pipeline, on extreme designs and scales ------------------------------

READING = dict(weighting="placement", crossing="surface", trap="sector", bounce="normal_cone",
               placement="polar", throw_limit="r_ex", placement_centre="crown", orientation="euler")


def test_all_readings_through_the_pipeline_with_their_notes():
    from meshstaple.config import Config, ModelSpec, SamplingSpec
    from meshstaple.model.pipeline import run_particle

    outputs = ("v_ex", "phi", "r_ex", "p_v", "p_e", "p_et", "p_t", "phi_t")
    cfg = Config(model=ModelSpec(outputs=outputs, **READING), sampling=SamplingSpec(samples=8192, seed=2))
    res = run_particle(staple(angle=60), cfg)
    assert all(math.isfinite(e.value) and e.stderr > 0 for e in res.results.values())
    assert res.extra["v_ex_estimator"] == "union"  # rqmc maps its points to Haar rotations only
    assert 0.0 <= res.extra["undirected_fraction"] < 0.01


@pytest.mark.parametrize("kwargs", [dict(angle=0.5, leg=0.4), dict(leg=1e-3), dict(diameter=1e-4), dict(diameter=0.3),
                                    dict(leg=3.0, angle=100)])
def test_extreme_designs_under_every_reading(kwargs):
    res = base_model(**READING).run(staple(**kwargs), 0.4, seed=3, budget=budget(6000))
    for key, e in res.probabilities.items():
        if key == "p_et" and res.probabilities["p_e"].value == 0:
            assert math.isnan(e.value)
            continue
        assert math.isfinite(e.value) and 0 <= e.value <= 1 and math.isfinite(e.stderr), key


@pytest.mark.parametrize("scale", [1e-6, 1e6])
def test_readings_are_scale_invariant(scale):
    p = staple(angle=60)
    model = base_model(**READING)
    a = model.run(p, 0.37, seed=2, budget=budget(4096)).probabilities
    b = model.run(p.scaled(scale), 0.37 * scale, seed=2, budget=budget(4096)).probabilities
    for key in a:
        assert b[key].value == pytest.approx(a[key].value, rel=1e-9, abs=1e-12), key


def test_config_words_are_the_registries_words():
    from meshstaple.config import ModelSpec, SamplingSpec
    from meshstaple.model.tbt import CENTRES, CROSSING, MESH_NORMALS, ORIENTATIONS, PLACEMENTS, THROW_LIMITS
    from meshstaple._kernels.tbt import WEIGHTINGS

    assert ModelSpec.rule("crossing").options == CROSSING
    assert ModelSpec.rule("weighting").options == WEIGHTINGS
    assert ModelSpec.rule("placement_centre").options == CENTRES
    assert ModelSpec.rule("placement").options == tuple(PLACEMENTS)
    assert ModelSpec.rule("throw_limit").options == THROW_LIMITS
    assert ModelSpec.rule("orientation").options == ORIENTATIONS
    assert SamplingSpec.rule("mesh_normals").options == MESH_NORMALS


def test_euler_orientations_reach_the_excluded_volume():
    """A rod's V_ex under uniform Euler angles: the union estimator is exact per rotation,
    |A| = 4/3 pi rho^3 + 2 pi rho^2 L + 2 rho L^2 |sin gamma|, so it must match the
    Euler-angle average of |sin gamma| by quadrature, within 3 standard errors."""
    from meshstaple.model.excluded_volume import ExcludedVolume
    from meshstaple.model.montecarlo import Budget
    from meshstaple.particle import backbone

    L, d = 1.0, 0.05
    rod = backbone([[0, 0, 0], [L, 0, 0]], [[0, 1]], diameter=d)
    rho = d
    n = 400
    a = (np.arange(n) + 0.5) / n
    al, be, ga = np.meshgrid(2 * np.pi * a, np.pi * a, 2 * np.pi * a, indexing="ij", sparse=True)
    # x . Rz(al) Ry(be) Rz(ga) x, the cosine of the angle between the rods
    cos = np.cos(al) * np.cos(be) * np.cos(ga) - np.sin(al) * np.sin(ga)
    mean_sin = np.sqrt(np.clip(1 - cos**2, 0, 1)).mean()
    exact = 4 / 3 * np.pi * rho**3 + 2 * np.pi * rho**2 * L + 2 * rho * L**2 * mean_sin
    haar = 4 / 3 * np.pi * rho**3 + 2 * np.pi * rho**2 * L + 2 * rho * L**2 * np.pi / 4
    res = ExcludedVolume(orientation="euler").run(rod, seed=3, budget=Budget(samples=200000))
    assert res.estimator == "union"
    assert abs(res.v_ex.z(exact)) < 3
    assert abs(res.v_ex.z(haar)) > 10  # the hypothesis is distinguishable from Haar


def test_rqmc_refuses_euler_orientations():
    from meshstaple.model.excluded_volume import ExcludedVolume

    with pytest.raises(InputError, match="sampling.estimator: rqmc maps its points to Haar rotations"):
        ExcludedVolume(estimator="rqmc", orientation="euler").run(staple(), seed=1)


def test_the_python_api_defaults_to_the_configs_reading():
    """ThrowBounceTangle's keyword defaults and the model declaration's defaults name the same reading."""
    import inspect

    from meshstaple.config import ModelSpec
    from meshstaple.model.tbt import ThrowBounceTangle

    params = inspect.signature(ThrowBounceTangle).parameters
    for key in ("orientation", "pancake_rule", "bounce", "bounce_cone", "trap", "placement_centre", "weighting",
                "crossing", "placement", "throw_limit"):
        assert params[key].default == ModelSpec.default(key), key


def test_a_leg_split_by_a_node_bounds_its_corner_whole():
    """A barb's root splits the leg: the corner-following traps must see the same corner as the unsplit staple.

    Structural: the corner's edges are the crown and both pieces of the leg. Monte Carlo (seed 3, 8192
    placements, same streams): p_et of the split staple and of a barbed staple with a 1e-3 barb within
    3 standard errors of the plain staple's (the split staple's was 22 % lower before the fix).
    """
    from meshstaple.model.tbt import ThrowBounceTangle, net_corners
    from meshstaple.particle import backbone
    from meshstaple.particle.factories import barbed_staple

    kw = dict(leg=0.49, angle=45.0, twist=13.0)
    plain = staple(**kw)
    ta, a, b, tb = plain.nodes
    nodes = [x.tolist() for x in (ta, a + 0.85 * (ta - a), a, b, b + 0.85 * (tb - b), tb)]
    split = backbone(nodes, [[0, 1], [1, 2], [2, 3], [3, 4], [4, 5]], nets=[[0, 2, 3, 5]], diameter=plain.thickness)
    assert sorted(map(sorted, net_corners(split)[2].tolist())) == [[0, 1, 2], [2, 3, 4]]
    barbed = barbed_staple(barb_length=1e-3, barb_angle=160.0, barb_position=0.85, **kw)
    ref = ThrowBounceTangle().run(plain, 0.45, seed=3, budget=budget(8192)).probabilities["p_et"]
    for p in (split, barbed):
        e = ThrowBounceTangle().run(p, 0.45, seed=3, budget=budget(8192)).probabilities["p_et"]
        assert abs(e.value - ref.value) <= Z * math.hypot(e.stderr, ref.stderr), (e, ref)
