"""``show --pairs`` draws the run's own placements: the first engaged and entangled directors."""

import numpy as np

from meshstaple.config import Config, ModelSpec, SamplingSpec
from meshstaple.engine.capsule import CapsuleBackend
from meshstaple.model.tbt import ThrowBounceTangle, bounce
from meshstaple.particle import staple
from meshstaple.plots.pairs import render_pairs, sample_pairs

ENGINE = CapsuleBackend()


def test_pictured_pairs_are_the_models_own():
    p = staple(angle=60)
    cfg = Config(model=ModelSpec(bounce="reflection_cone", bounce_cone=30.0), sampling=SamplingSpec(seed=4))
    eng, ent = sample_pairs(p, 0.37, cfg)
    # they are rows of the run's placements, with the run's seed and chunk
    pl = ThrowBounceTangle.from_spec(cfg.model, cfg.sampling).placements(p, 0.37, seed=4, chunk=cfg.sampling.tbt_chunk,
                                                                         index=eng["chunk"], count=4096)
    d = pl.detail
    first = np.flatnonzero(d["engaged"] == 1.0)[0]
    assert (d["placement"][first], d["direction"][first]) == (eng["placement"], eng["throw"])
    # the engine agrees: engaged at contact, and the bounce traps and lies in the reflection cone
    for pair in (eng, ent):
        assert ENGINE.net_crossings(p, p, pair["rotation"], pair["position"]).engaged.tolist() == [True]
    assert bounce(p, ent["rotation"], ent["position"], ent["bounce"][None]).tolist() == [True]
    u, n, b = ent["direction"], ent["normal"], ent["bounce"]
    reflection = u - 2 * (u @ n) * n
    assert b @ n >= 0 and b @ reflection >= np.cos(np.radians(30.0)) - 1e-12


def test_render_pairs(tmp_path):
    cfg = Config(model=ModelSpec(outputs=("p_t",)), sampling=SamplingSpec(samples=20000, seed=1))
    fig = render_pairs(staple(angle=60), cfg, tmp_path / "pairs.png")
    assert (tmp_path / "pairs.png").stat().st_size > 10000
    assert "placement" in fig.axes[0].get_title() and "placement" in fig.axes[1].get_title()
