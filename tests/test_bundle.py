"""The virtual pick-up test: a settled bundle has no overlaps, links follow the geometry, a lift takes a chain."""

import numpy as np
import pytest

import meshstaple as ms
from meshstaple._kernels.pour import chain_gaps
from meshstaple.bundle.network import find_links, lifted
from meshstaple.bundle.pour import Bundle, pour_bundle
from meshstaple.bundle.tool import three_staple_tool

HOOK = ms.staple(crown=1.0, leg=0.5, angle=60.0, diameter=0.035)
STANDARD = ms.staple(crown=1.0, leg=0.5, angle=90.0, diameter=0.035)
SMALL = dict(settle=20, sweeps=10, step=0.2, temperature=0.02)


def small_bundle(particle, seed=3, index=0, n=40):
    tool = three_staple_tool(1.0, 0.1, 0.1, 6.0)
    return pour_bundle(particle, n, 1.4, tool, seed=seed, index=index, **SMALL)


@pytest.fixture(scope="module")
def hooks():
    return small_bundle(HOOK)


def test_a_settled_bundle_has_no_overlap_and_stays_in_its_container(hooks):
    b = hooks
    n = b.n
    pairs = np.array([(i, j) for i in range(n) for j in range(i + 1, n)], dtype=np.int64)
    gaps = chain_gaps(np.ascontiguousarray(HOOK.body_segments), 0.5 * HOOK.thickness,
                      np.ascontiguousarray(b.rotations.reshape(-1, 9)), b.positions, pairs)
    assert gaps.min() > 0.0  # every pair, not only neighbours: centreline distance above d
    r = 0.5 * HOOK.thickness
    pts = b.segments().reshape(-1, 3)
    assert pts[:, 2].min() >= r * (1 - 1e-12)
    assert np.hypot(pts[:, 0], pts[:, 1]).max() <= (b.radius - r) * (1 + 1e-12)
    assert find_links(b).min_gap > 0.0  # the tool's staples are cleared too
    assert b.heights[-1] < b.heights[0]  # gravity settled the bundle


def test_same_seed_same_bundle_same_fraction(hooks):
    again = small_bundle(HOOK)
    assert np.array_equal(again.positions, hooks.positions)
    assert np.array_equal(again.rotations, hooks.rotations)
    assert np.array_equal(lifted(find_links(again)), lifted(find_links(hooks)))
    other = small_bundle(HOOK, index=1)
    assert not np.array_equal(other.positions, hooks.positions)


def test_rods_give_no_links_and_nothing_is_lifted():
    rods = small_bundle(ms.staple(crown=1.0, leg=0.5, angle=180.0, diameter=0.035))
    links = find_links(rods)
    assert len(links.pairs) > 0
    assert not links.engaged.any()
    assert len(links.hangs) == 0
    assert len(lifted(links)) == 0


def _link_pose(k, top):
    """Link k of a chain of standard staples, each a vertical "]" turned 90 degrees about z from the one above.

    The crown stands vertical, the legs point horizontally; link k + 1's
    upper leg passes through link k's net 0.1 above its lower leg, and link
    k's lower leg through link k + 1's net. Link 0 hangs from the tool's
    first staple (crown along x at height ``top``).
    """
    base = np.array([[0.0, 1.0, 0.0], [0.0, 0.0, 1.0], [1.0, 0.0, 0.0]])  # crown -> z, legs -> +x
    quarter = np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])
    crown_mid = STANDARD.body_nodes[[1, 2]].mean(axis=0)
    mid = np.array([0.25, -0.25, top + 0.1 - 0.5])  # legs along +y, the upper one 0.1 above the tool crown
    rot = quarter @ base
    for _ in range(k):
        mid = mid + rot @ np.linalg.inv(base) @ np.array([0.25, -0.25, -0.9])
        rot = quarter @ rot
    return rot, mid - rot @ crown_mid


def chain_bundle(links, removed=()):
    tool = three_staple_tool(1.0, 5.0, 0.1, 8.0)
    top = tool.positions[0] + tool.rotations[0] @ STANDARD.body_nodes[[1, 2]].mean(axis=0)
    poses = [_link_pose(k, top[2]) for k in range(links) if k not in removed]
    rot = np.array([p[0] for p in poses])
    pos = np.array([p[1] for p in poses])
    return Bundle(STANDARD, rot, pos, 10.0, tool, np.zeros(1), np.zeros(0), 0, 0, 0.0)


def test_a_hand_built_chain_is_lifted_whole_and_breaks_below_a_removed_link():
    chain = chain_bundle(4)
    links = find_links(chain)
    assert links.min_gap > 0.0
    assert links.engaged.sum() == 3  # consecutive links engage, and only they
    hangs = {tuple(h) for h in links.hangs}
    assert {(4, 0), (0, 1), (1, 2), (2, 3)} <= hangs  # the tool's first staple is node 4
    assert lifted(links).tolist() == [0, 1, 2, 3]
    broken = chain_bundle(4, removed=(1,))  # links 0, 2, 3 remain, as particles 0, 1, 2
    assert lifted(find_links(broken)).tolist() == [0]


@pytest.mark.parametrize("setting,key", [("pickup.setle=3", "pickup.setle"), ("pickup.step=2", "pickup.step"),
                                         ("pickup.tool=fork", "pickup.tool"), ("pickup.particles=0", "pickup.particles")])
def test_bad_pickup_keys_exit_2_naming_the_key(tmp_path, capsys, setting, key):
    from meshstaple.cli import main

    cfg = tmp_path / "c.yaml"
    cfg.write_text("particle: {kind: staple, angle: 60}\n")
    assert main(["pickup", str(cfg), "--set", setting, "-o", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith(f"meshstaple: error: {key}:")
    assert not (tmp_path / "out").exists()


def test_pickup_command_writes_json_picture_scene_and_resumes(tmp_path, capsys):
    import json

    from meshstaple.cli import main

    cfg = tmp_path / "c.yaml"
    cfg.write_text("particle: {kind: staple, angle: 60}\n"
                   "pickup: {particles: 12, bundles: 2, container_diameter: 2.0, settle: 5, sweeps: 2}\n")
    out = tmp_path / "out"
    assert main(["pickup", str(cfg), "-o", str(out)]) == 0
    data = json.loads((out / "pickup.json").read_text())
    assert data["fraction"]["n"] == 2 and data["fraction"]["stderr"] is not None
    assert [b["index"] for b in data["bundles"]] == [0, 1]
    assert data["min_gap_l"] > 0
    assert (out / "bundle.png").stat().st_size > 0 and (out / "bundle.ply").stat().st_size > 0
    first = (out / "bundles" / "bundle_0.json").read_text()
    assert main(["pickup", str(cfg), "-o", str(out), "--bundles", "3"]) == 0  # resumes: bundles 0, 1 kept
    assert (out / "bundles" / "bundle_0.json").read_text() == first
    again = json.loads((out / "pickup.json").read_text())
    assert again["bundles"][:2] == data["bundles"] and len(again["bundles"]) == 3


def test_a_sweep_stores_pickup_outputs_and_run_refuses_them(tmp_path, capsys):
    import yaml

    from meshstaple.cli import main
    from meshstaple.config import load_config
    from meshstaple.sweep.run import run_sweep
    from meshstaple.sweep.store import Store

    raw = {"particle": {"kind": "staple"}, "model": {"outputs": ["pickup_fraction", "pickup_degree"]},
           "pickup": {"particles": 12, "bundles": 2, "container_diameter": 2.5, "settle": 5, "sweeps": 2},
           "sweep": {"grid": {"particle.angle": [60, 180]}}}
    path = tmp_path / "s.yaml"
    path.write_text(yaml.safe_dump(raw))
    cfg = load_config(path)
    report = run_sweep(cfg, tmp_path / "s.sqlite", workers=1, progress=False)
    assert not report.failed and not report.rejected
    with Store(tmp_path / "s.sqlite", create=False) as st:
        rows = sorted(st.rows(), key=lambda r: r["particle.angle"])
        assert {"pickup_fraction", "pickup_degree"} <= set(st.outputs())
    assert [r["pickup.particles"] for r in rows] == [12, 12]  # the pick-up keys are part of the design
    assert rows[1]["pickup_degree"] == 0.0 and rows[1]["pickup_fraction"] == 0.0  # rods
    assert main(["run", str(path)]) == 2
    assert "model.outputs: pickup_fraction is made by the pick-up test" in capsys.readouterr().err
    assert load_config(path, ["model.outputs=[phi]"]).hash() != cfg.hash()
    assert load_config(path, ["pickup.seed=2"]).hash() != cfg.hash()
