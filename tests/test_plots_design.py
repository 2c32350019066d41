"""Design figures: three views, to scale, headless and free of global state."""

import subprocess
import sys

import numpy as np
import pytest
import trimesh
from matplotlib.collections import PatchCollection, PolyCollection
from matplotlib.colors import to_rgba
from matplotlib.figure import Figure

from meshstaple.mesh.load import load_mesh_particle
from meshstaple.particle import barbed_staple, sphere, staple, star
from meshstaple.plots.design import NET_COLOUR, render_design


def backbone_bounds(ax):
    (collection,) = [c for c in ax.collections if isinstance(c, PatchCollection)]
    points = np.concatenate([p.vertices for p in collection.get_paths()])
    return points.min(axis=0), points.max(axis=0)


def net_collections(ax):
    return [c for c in ax.collections if isinstance(c, PolyCollection)
            and np.allclose(c.get_facecolor()[0][:3], to_rgba(NET_COLOUR)[:3])]


def test_three_views_with_title(tmp_path):
    particle = staple(angle=60.0, twist=30.0)
    path = tmp_path / "design.png"
    fig = render_design(particle, path)
    assert isinstance(fig, Figure)
    assert [ax.get_title() for ax in fig.axes] == ["xy view", "xz view", "yz view"]
    title = fig.get_suptitle()
    assert title.startswith("staple: round d = 0.035") and f"V = {particle.volume:.4g}" in title
    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_backbone_is_drawn_to_scale():
    particle = staple(diameter=0.1)  # crown on x from -0.5 to 0.5, legs up to y = 0.5
    ax = render_design(particle).axes[0]
    low, high = backbone_bounds(ax)
    centre = particle.centroid[:2]
    assert np.allclose(low, np.array([-0.55, -0.05]) - centre, atol=1e-9)
    assert np.allclose(high, np.array([0.55, 0.55]) - centre, atol=1e-9)


def test_all_views_share_one_scale():
    fig = render_design(barbed_staple(section="square"))
    limits = {ax.get_xlim() for ax in fig.axes} | {ax.get_ylim() for ax in fig.axes}
    assert len(limits) == 1


def test_nets_are_highlighted():
    fig = render_design(star(4, layout="spatial"))
    assert all(len(net_collections(ax)) == 1 for ax in fig.axes)
    assert all(len(net_collections(ax)) == 0 for ax in render_design(sphere()).axes)


def test_draws_into_given_axes():
    fig = Figure()
    axes = fig.subplots(1, 3)
    assert render_design(staple(section="square"), ax=axes) is fig
    with pytest.raises(ValueError, match="three Axes"):
        render_design(staple(), ax=axes[:2])


def test_imported_surface(tmp_path):
    trimesh.creation.box(extents=[2.0, 1.0, 0.2]).export(tmp_path / "plate.stl")
    fig = render_design(load_mesh_particle(tmp_path / "plate.stl"))
    assert fig.get_suptitle().startswith("mesh: surface 2 x 1 x 0.2")


def test_no_pyplot_and_matplotlib_only_in_plots(tmp_path):
    script = f"""
import sys
import meshstaple.mesh, meshstaple.particle
assert "matplotlib" not in sys.modules, "matplotlib imported outside plots/"
from meshstaple.plots.design import render_design
render_design(meshstaple.particle.staple(), {str(tmp_path / "a.png")!r})
assert "matplotlib.pyplot" not in sys.modules
"""
    subprocess.run([sys.executable, "-c", script], check=True)
