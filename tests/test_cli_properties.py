"""Property tests through the command line and the mesher: random and mutated configs, random designs.

* ``meshstaple run`` on a config drawn from the declaration, then mutated
  (types, magnitudes, missing, extra and foreign keys), exits 0 with every
  output finite or named by a note, or exits 2 with one line naming a key.
* A random design either meshes watertight or is refused naming a key.

Sample counts are capped so that each example costs well under a second
once the kernels are compiled.
"""

import io
import json
import math
import tempfile
from contextlib import redirect_stderr, redirect_stdout
from pathlib import Path

import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from meshstaple.cli import main
from meshstaple.config import Config, ModelSpec, parse_config
from meshstaple.errors import InputError
from meshstaple.mesh import build_mesh
from meshstaple.particle.kinds import build_particle
from tests.test_config_properties import SECTIONS, configs, mutated

CHEAP = settings(max_examples=12, deadline=None, derandomize=True,
                 suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])
COMPILED = ("bounce", "trap", "crossing", "weighting")
# a star's exact volume (pf) costs O(arms^2) per quadrature ray at its hub: 51 arms take 45 s; test_mesh_build
# checks a 7-armed star's volume against its mesh, so the CLI examples keep to 8
MAX_ARMS = 8
CAPS = {"samples": 128, "chunk": 64, "tbt_chunk": 64, "segments": 8, "directions": 4, "rotation_points": 4,
        "scrambles": 16}


def cheap(raw: dict) -> dict:
    """The same config with its sizes and a star's arms capped and the TBT rules at their defaults (each rule
    combination compiles its own kernel: the config tests cover their values). Values of another type are left for
    the rules to refuse."""
    model = raw.get("model")
    if isinstance(model, dict):
        for key in COMPILED:
            if model.get(key) in ModelSpec.rule(key).options:
                model.pop(key)
    particle = raw.get("particle")
    arms = particle.get("arms") if isinstance(particle, dict) else None
    if isinstance(arms, int) and not isinstance(arms, bool) and arms > MAX_ARMS:
        particle["arms"] = MAX_ARMS
    sampling = raw.get("sampling")
    if isinstance(sampling, dict):
        for key, cap in CAPS.items():
            v = sampling.get(key)
            if isinstance(v, int) and not isinstance(v, bool) and v > cap:
                sampling[key] = cap
        sampling.pop("time_budget", None)
        sampling.setdefault("samples", CAPS["samples"])
        sampling.setdefault("chunk", CAPS["chunk"])
        sampling.setdefault("tbt_chunk", CAPS["tbt_chunk"])
    return raw


def names_a_key(line: str, raw: dict) -> bool:
    key = line[len("meshstaple: error: "):].split(":")[0]
    head = key.split(".")[0].split("[")[0]
    return head in Config.sections() or head in {str(k) for k in raw} or key.endswith(".yaml")


def run_cli(raw: dict) -> tuple[int, str, dict | None]:
    err = io.StringIO()
    with tempfile.TemporaryDirectory() as tmp:
        path, out = Path(tmp) / "c.yaml", Path(tmp) / "o.json"
        path.write_text(yaml.safe_dump(raw))
        with redirect_stderr(err), redirect_stdout(io.StringIO()):
            code = main(["run", str(path), "--json", str(out)])
        result = json.loads(out.read_text()) if out.exists() else None
    return code, err.getvalue(), result


def assert_finite_or_noted(result: dict):
    notes = " ".join(result["notes"])
    for name, est in result["results"].items():
        if est["value"] is None or est["stderr"] is None or not math.isfinite(est["stderr"]):
            assert name in notes, (name, result["notes"])


@CHEAP
@given(st.one_of(configs(), mutated()))
def test_run_exits_0_with_finite_or_noted_outputs_or_2_naming_a_key(raw):
    code, err, result = run_cli(cheap(raw))
    lines = err.strip().splitlines()
    if code == 2:
        assert len(lines) == 1 and lines[0].startswith("meshstaple: error: "), err
        assert names_a_key(lines[0], raw), lines[0]
    else:
        assert code == 0, err
        assert "Traceback" not in err and not any("error" in ln for ln in lines), err
        assert_finite_or_noted(result)


PARTICLE = configs().map(lambda raw: raw["particle"]).filter(lambda p: p["kind"] != "mesh")


@settings(max_examples=15, deadline=None, derandomize=True, suppress_health_check=[HealthCheck.too_slow])
@given(PARTICLE, st.sampled_from([4, 6, 8]))
def test_random_designs_mesh_watertight_or_are_refused(particle, segments):
    try:
        p = build_particle(parse_config({"particle": particle}).particle)
        mesh = build_mesh(p, segments)
    except InputError as exc:
        assert exc.key.split(".")[0] in SECTIONS or exc.key.startswith("mesh."), str(exc)
        assert "\n" not in str(exc) and len(str(exc)) <= 500
        return
    assert mesh.is_watertight and mesh.is_volume, particle
    assert mesh.volume > 0
