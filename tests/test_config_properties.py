"""Property tests of the config layer: configs drawn from the declaration, then mutated.

Every draw must give a valid Config (which round-trips through YAML and
``to_raw`` to the same hash, and builds a particle or refuses it naming a
particle key) or an InputError of one short line naming a key.
"""

import math

import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from meshstaple.config import KINDS, Config, ModelSpec, ParticleSpec, SamplingSpec, parse_config
from meshstaple.config.reader import parse_yaml
from meshstaple.errors import InputError
from meshstaple.particle.kinds import build_particle
from meshstaple.particle.spec import CrossSectionRule, Edges, Nets, Points
from meshstaple.schema import Angle, Choice, Choices, Count, FilePath, Fraction, Length, Maybe, PowerOfTwo, Real

SETTINGS = settings(max_examples=120, deadline=None, derandomize=True,
                    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])
SECTIONS = {"particle": ParticleSpec, "model": ModelSpec, "sampling": SamplingSpec}


def value_of(rule):
    """A strategy of values the rule accepts."""
    if isinstance(rule, Maybe):
        return st.one_of(st.none(), value_of(rule.rule))
    if isinstance(rule, Length):
        return st.floats(-3, 3).map(lambda e: round(10.0**e, 6))
    if isinstance(rule, (Angle, Fraction, Real)):
        lo = max(rule.lo, -720.0) if math.isfinite(rule.lo) else -720.0
        hi = min(rule.hi, 720.0)
        return st.floats(lo, hi, exclude_min=rule.open_lo, exclude_max=rule.open_hi or hi < rule.hi)
    if isinstance(rule, PowerOfTwo):
        return st.sampled_from([2**k for k in range(64) if rule.lo <= 2**k <= rule.hi])
    if isinstance(rule, Count):
        return st.integers(rule.lo, min(rule.hi, rule.lo + 64))
    if isinstance(rule, Choice):
        return st.sampled_from(rule.options)
    if isinstance(rule, Choices):
        return st.lists(st.sampled_from(rule.options), min_size=1, max_size=4)
    if isinstance(rule, CrossSectionRule):
        side = st.floats(0.01, 0.1)
        return st.one_of(st.sampled_from(["round", "square"]), st.tuples(side, side).map(
            lambda ab: {"rectangle": list(ab)}))
    if isinstance(rule, Points):
        return st.lists(st.lists(st.floats(-2, 2), min_size=3, max_size=3), min_size=1, max_size=8)
    if isinstance(rule, Edges):
        return st.lists(st.lists(st.integers(0, 7), min_size=2, max_size=2), max_size=8)
    if isinstance(rule, Nets):
        return st.lists(st.lists(st.integers(0, 7), min_size=3, max_size=5), max_size=3)
    if isinstance(rule, FilePath):
        return st.just("no-such-part.stl")
    raise AssertionError(f"no strategy for {rule}")


@st.composite
def configs(draw):
    """A raw config whose every key and value the declaration accepts."""
    kind = draw(st.sampled_from(sorted(KINDS)))
    particle = {"kind": kind}
    for key in KINDS[kind].keys:
        rule = ParticleSpec.rule(key)
        if key in KINDS[kind].required:
            particle[key] = draw(value_of(rule.rule if isinstance(rule, Maybe) else rule))
        elif draw(st.booleans()):
            particle[key] = draw(value_of(rule))
    raw = {"particle": particle}
    for name in ("model", "sampling"):
        spec = SECTIONS[name]
        raw[name] = {k: draw(value_of(spec.rule(k))) for k in spec.keys() if draw(st.booleans())}
    if "samples" in raw["sampling"]:
        raw["sampling"]["samples"] = min(raw["sampling"]["samples"], 1000)
    return raw


WRONG = st.one_of(st.text(max_size=12), st.lists(st.integers(), max_size=3), st.dictionaries(st.text(max_size=3),
                  st.integers(), max_size=2), st.none(), st.booleans(),
                  st.sampled_from([math.nan, math.inf, -math.inf, 1e308, -1e308, 1e-308, 0, -1, 10**30, 2**64]))


@st.composite
def mutated(draw):
    raw = draw(configs())
    how = draw(st.sampled_from(["type", "magnitude", "missing", "extra", "foreign", "section"]))
    name = draw(st.sampled_from(sorted(raw)))
    body = raw[name]
    if how == "type" and body:
        body[draw(st.sampled_from(sorted(body)))] = draw(WRONG)
    elif how == "magnitude":
        numeric = sorted(k for k, v in body.items() if isinstance(v, (int, float)) and not isinstance(v, bool))
        if numeric:
            key = draw(st.sampled_from(numeric))
            body[key] = body[key] * draw(st.sampled_from([1e300, 1e-300, -1.0, 1e15, 1e-15]))
    elif how == "missing" and body:
        del body[draw(st.sampled_from(sorted(body)))]
    elif how == "extra":
        body[draw(st.text(min_size=1, max_size=10))] = draw(WRONG)
    elif how == "foreign":
        other = sorted(set(ParticleSpec.keys()) - set(KINDS[raw["particle"]["kind"]].keys) - {"kind"})
        if other:
            key = draw(st.sampled_from(other))
            raw["particle"][key] = draw(value_of(ParticleSpec.rule(key)))
    elif how == "section":
        raw[draw(st.text(min_size=1, max_size=10).filter(lambda s: s not in Config.sections()))] = {}
    return raw


def assert_one_line_naming_a_key(exc: InputError, raw: dict):
    """One short line whose key is a declared key (with an index) or the unknown name the config used."""
    text = str(exc)
    assert "\n" not in text and len(text) <= 500, text
    if exc.key in {" ".join(str(k).split()) for k in raw}:
        assert "unknown section" in text
        return
    head = exc.key.split(".")[0]
    assert head in Config.sections(), (exc.key, text)
    if head in SECTIONS and "unknown key" not in text:
        leaf = exc.key.split(".")[1].split("[")[0]
        assert leaf in SECTIONS[head].keys(), exc.key


def check_valid(cfg: Config):
    again = parse_config(cfg.to_raw())
    assert again.hash() == cfg.hash()
    assert parse_yaml(yaml.safe_dump(cfg.to_raw()), "t") == cfg.to_raw()
    try:
        build_particle(cfg.particle)
    except InputError as exc:
        assert exc.key.startswith("particle."), str(exc)
        assert "\n" not in str(exc) and len(str(exc)) <= 500


@SETTINGS
@given(configs())
def test_configs_drawn_from_the_declaration_are_valid(raw):
    check_valid(parse_config(raw))


@SETTINGS
@given(mutated())
def test_mutated_configs_are_valid_or_refused_in_one_line_naming_a_key(raw):
    try:
        cfg = parse_config(raw)
    except InputError as exc:
        assert_one_line_naming_a_key(exc, raw)
    else:
        check_valid(cfg)


@SETTINGS
@given(mutated())
def test_the_same_holds_through_yaml_text(raw):
    try:
        text = yaml.safe_dump(raw)
    except yaml.YAMLError:
        return
    try:
        cfg = parse_config(parse_yaml(text, "t.yaml"))
    except InputError as exc:
        if exc.key != "t.yaml":
            assert_one_line_naming_a_key(exc, raw)
    else:
        check_valid(cfg)


@SETTINGS
@given(st.sampled_from(sorted(KINDS)), st.data())
def test_rules_are_idempotent(kind, data):
    for key in KINDS[kind].keys:
        rule = ParticleSpec.rule(key)
        value = rule(f"particle.{key}", data.draw(value_of(rule)))
        assert rule(f"particle.{key}", value) == value
