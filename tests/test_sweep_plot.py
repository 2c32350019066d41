"""The paper's figure set from sweep stores: which figure each store makes."""

import math

import pytest

from meshstaple.cli import main
from meshstaple.config import OUTPUTS, parse_config
from meshstaple.plots.paper import classify, load, plot_stores
from meshstaple.sweep.grid import expand
from meshstaple.sweep.store import Store, design_row
from tests.test_sweep_store import shown_path

PNG = b"\x89PNG\r\n\x1a\n"


def fake_store(path, grid, outputs=OUTPUTS, skip=(), **sections):
    """A store of made-up but smooth results, written without running any model."""
    raw = {"model": {"outputs": list(outputs)}, "sampling": {"samples": 1000}, "sweep": {"grid": grid,
                                                                                          "skip": list(skip)}}
    for name, body in sections.items():
        raw.setdefault(name, {}).update(body)
    with Store(path) as st:
        for d in expand(parse_config(raw, name=path.stem)).designs:
            p = d.config.particle
            base = math.sin(math.radians(p.angle)) * p.leg / (1 + p.leg) / (1 + p.diameter) + 0.01 * p.twist / 180
            results = {o: (base * (k + 1), 0.02 * base + 1e-4, 1000) for k, o in enumerate(outputs)}
            st.add(design_row(d, 1, {"results": results, "samples": 1000, "seed": d.seed, "wall_s": 0.0,
                                     "backend": "capsule", "version": "test", "notes": []}))
    return path


@pytest.fixture(scope="module")
def stores(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("stores")
    twist = {"particle.angle": [60, 90], "particle.twist": {"linspace": [0, 180, 7]}}
    return {
        "theta": fake_store(tmp / "theta.sqlite", {"particle.angle": {"linspace": [0, 180, 10]}}),
        "leg": fake_store(tmp / "leg.sqlite", {"particle.leg": {"linspace": [0.1, 1.5, 8]}}),
        "thickness": fake_store(tmp / "thick.sqlite", {"particle.diameter": {"linspace": [0.035, 0.065, 4]}}),
        "twist": fake_store(tmp / "twist.sqlite", twist),
        "pancake": fake_store(tmp / "pancake.sqlite", twist, model={"orientation": "pancake"}),
        "map": fake_store(tmp / "map.sqlite", {"particle.angle": {"linspace": [20, 120, 12]},
                                               "particle.leg": {"linspace": [0.05, 1.5, 12]}},
                          skip=["crossing_legs"]),
        "vex": fake_store(tmp / "vex.sqlite", {"particle.angle": [30, 60, 90]}, outputs=["v_ex", "phi"]),
        "other": fake_store(tmp / "other.sqlite", {"model.packing_constant": [8.75, 11.5]}, outputs=["phi"]),
    }


@pytest.mark.parametrize("name, family, x_key, series", [
    ("theta", "theta", "particle.angle", []),
    ("leg", "leg", "particle.leg", []),
    ("thickness", "thickness", "particle.diameter", []),
    ("twist", "twist", "particle.twist", ["particle.angle"]),
    ("pancake", "pancake", "particle.twist", ["particle.angle"]),
    ("map", "map", None, []),
    ("other", "generic", "model.packing_constant", []),
])
def test_family_follows_the_varying_parameters(stores, name, family, x_key, series):
    data = load(stores[name])
    assert (data.family, data.x_key, data.series) == (family, x_key, series)


def test_figure_set(stores, tmp_path):
    order = ["theta", "leg", "thickness", "twist", "pancake", "map", "other"]
    written = plot_stores([stores[k] for k in order], tmp_path)
    names = sorted(p.name for p in written)
    assert names == sorted(["fig3.png", "fig4.png", "fig5.png", "fig7.png", "fig9.png", "fig11.png", "fig12.png",
                            "fig13.png", "sweep_packing_constant.png"])
    for p in written:
        assert p.read_bytes()[:8] == PNG and p.stat().st_size > 10000


def test_only_the_figures_the_outputs_allow(stores, tmp_path, capsys):
    assert main(["plot", str(stores["vex"]), "-o", str(tmp_path)]) == 0
    assert capsys.readouterr().out.strip() == f"wrote {tmp_path / 'fig3.png'}"


def test_a_single_design_makes_no_figure(tmp_path, capsys):
    path = fake_store(tmp_path / "one.sqlite", {"particle.angle": [60]})
    assert classify(load(path).rows) == ("generic", None, [])
    assert main(["plot", str(path), "-o", str(tmp_path / "figs")]) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"meshstaple: error: {shown_path(path)}: no paper figure matches these stores")
    assert err.count("\n") == 1


def test_plot_of_missing_store_exits_2(tmp_path, capsys):
    assert main(["plot", str(tmp_path / "none.sqlite"), "-o", str(tmp_path)]) == 2
    assert "no such store" in capsys.readouterr().err



@pytest.mark.parametrize("key, values, words", [
    ("particle.cross_section", ["round", "square", {"rectangle": [0.03, 0.05]}],
     ['["rectangle", [0.03, 0.05]]', "round", "square"]),
    ("model.bounce", ["hemisphere", "normal_cone", "reflection_cone"], ["hemisphere", "normal_cone", "reflection_cone"]),
])
def test_a_non_numeric_axis_is_drawn_as_categories(tmp_path, capsys, monkeypatch, key, values, words):
    from matplotlib.figure import Figure

    from meshstaple.plots.paper import categories

    path = fake_store(tmp_path / "words.sqlite", {key: values, "particle.angle": [60, 90]}, outputs=["v_ex", "phi"])
    data = load(path)
    assert (data.family, data.x_key, data.series) == ("generic", key, ["particle.angle"])
    assert categories(data.rows, key) == words and categories(data.rows, "particle.angle") is None
    drawn, save = [], Figure.savefig
    monkeypatch.setattr(Figure, "savefig", lambda fig, *a, **k: (drawn.append(fig), save(fig, *a, **k))[1])
    assert main(["plot", str(path), "-o", str(tmp_path / "figs")]) == 0
    figure = tmp_path / "figs" / f"sweep_{key.split('.')[-1]}.png"
    assert capsys.readouterr().out.strip() == f"wrote {figure}"
    assert figure.read_bytes()[:8] == PNG and figure.stat().st_size > 10000
    (fig,) = drawn
    for ax in fig.axes:
        # the words label the positions 0..n-1; each series (theta) has a point and an error bar at each
        assert [t.get_text() for t in ax.get_xticklabels()] == words and list(ax.get_xticks()) == [0, 1, 2]
        assert len(ax.containers) == 2
        for bars in ax.containers:
            points = bars.lines[0]
            assert points.get_linestyle() == "None"
            assert [round(x) for x in points.get_xdata()] == [0, 1, 2]
            assert all(math.isfinite(y) for y in points.get_ydata())
            assert len(bars.lines[2][0].get_segments()) == 3
