"""Property-based fuzzing of every input loader (issue 11): the scenario, sweep and compare
loaders and ``--set`` get 10,600 generated documents in all (examples x BATCH). Each either loads or is
refused with a one-line :class:`ScenarioError`; any other exception (a traceback in the
CLI) fails the test, as does an example slower than the deadline (a hang).

The documents are built three ways: mutations of a valid scenario (right keys, hostile
values, so that validation goes deep), YAML text assembled from hostile fragments
(anchors, aliases, tags, brackets, tabs, document markers) and raw bytes. The loaders are
called in this process (no subprocess per document) so that the whole file runs in about
30-40 s.
"""

from __future__ import annotations

import copy
import math
from pathlib import Path

import pytest
import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from conftest import small_scenario
from twin.config.compare_spec import load_compare
from twin.config.sweep_spec import load_sweep
from twin.core.errors import ScenarioError
from twin.config.scenario import apply_set, load_scenario, parse_scenario
from twin.core.yaml_load import parse_yaml_text

BATCH = 10  # documents per generated example (hypothesis's own cost per example is the larger one here)
EXAMPLES = {"scenario": 350, "text": 350, "bytes": 50, "set": 150, "sweep": 80, "compare": 80}
FUZZ = dict(deadline=6000, database=None, derandomize=True,
            suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large, HealthCheck.filter_too_much,
                                   HealthCheck.function_scoped_fixture])

BASE = small_scenario(duration=1.0)
KEY_PATHS = [
    "name", "description", "duration", "seed", "physics.timestep", "physics.integrator", "plant.params",
    "plant.overrides.Dp", "plant.overrides.Jp", "plant.overrides.Ksp", "plant.motor_lag", "plant.stiffness",
    "plant.sensors.pitch_counts_per_rev", "plant.sensors.noise_std_deg", "plant.initial.pitch_deg",
    "plant.initial.yaw_rate_deg_s", "plant.dummy_mass", "plant.dummy_mass.mass", "plant.uncertainty.percent",
    "plant.actuator.delay", "reference.pitch", "reference.pitch.type", "reference.pitch.final_deg",
    "reference.pitch.time", "reference.yaw.amplitude_deg", "reference.yaw.period", "disturbances",
    "disturbances.0.amplitude", "disturbances.0.omega_rad_s", "disturbances.1.type", "controller",
    "controller.type", "controller.rate", "controller.pitch.k1", "controller.yaw", "controller.observer_poles",
    "controller.backend", "log.rate", "metrics.settle_window", "colour",
]
FRAGMENTS = ["&a ", "*a", "&b [*a, *a]", "[", "]", "{", "}", ": ", ":", "- ", "\n", "  ", "\t", "!!str ",
             "!!python/object:os.system ", "!!binary ", "<<: *a", "---\n", "...\n", "%YAML 1.1\n", "? ",
             "name", "duration", "controller", "type: sta3", "1e300", "-1e300", ".inf", ".nan", "0x1F",
             "9" * 40, "'", '"', "#", "|", ">", ",", "null", "~", "yes", "2001-13-45", "\u2028", "\x85", "\ufeff"]

finite = st.floats(allow_nan=False, allow_infinity=False)
scalars = (st.none() | st.booleans() | st.integers(-(2**70), 2**70) | st.floats() | finite.map(lambda x: x * 1e300)
           | st.text(max_size=12) | st.sampled_from(["sta3", "pd", "step", "sine", "Euler", "RK4", "compiled",
                                                     "gravity", "pitch", "torque", "fellag2024", "1e-3"]))
keys = st.sampled_from(["type", "k1", "value", "x", "pitch", "rate", "", "t y", "\n"])
values = scalars | st.lists(scalars, max_size=3) | st.dictionaries(keys, scalars | st.lists(scalars, max_size=2),
                                                                   max_size=3)


def _set_path(raw: dict, path: str, value) -> None:
    node = raw
    keys = path.split(".")
    for key in keys[:-1]:
        if isinstance(node, list):
            if not (key.isdigit() and int(key) < len(node)):
                return
            node = node[int(key)]
        elif isinstance(node, dict):
            if not isinstance(node.get(key), (dict, list)):
                node[key] = {}
            node = node[key]
        else:
            return
    if isinstance(node, dict):
        node[keys[-1]] = value
    elif isinstance(node, list) and keys[-1].isdigit() and int(keys[-1]) < len(node):
        node[int(keys[-1])] = value


@st.composite
def mutated_scenarios(draw) -> dict:
    raw = copy.deepcopy(BASE)
    for path, value in draw(st.lists(st.tuples(st.sampled_from(KEY_PATHS), values), min_size=1, max_size=3)):
        _set_path(raw, path, value)
    return raw


def _refused_or_loaded(load, *args, **kwargs) -> None:
    """The property: ``load`` returns, or raises a one-line ScenarioError."""
    try:
        load(*args, **kwargs)
    except ScenarioError as err:
        text = str(err)
        assert len(text.splitlines()) == 1 and len(text) < 600, text


def batches(strategy, size: int = BATCH):
    return st.lists(strategy, min_size=size, max_size=size)


@settings(max_examples=EXAMPLES["scenario"], **FUZZ)
@given(batches(mutated_scenarios()))
def test_mutated_scenarios_load_or_get_one_line(docs):
    for raw in docs:
        _refused_or_loaded(parse_scenario, raw, "fuzz.yaml")


def _text_then_scenario(text: str) -> None:
    raw = parse_yaml_text(text, "fuzz.yaml")
    if isinstance(raw, dict):
        parse_scenario(raw, "fuzz.yaml")


@settings(max_examples=EXAMPLES["text"], **FUZZ)
@given(batches(st.lists(st.sampled_from(FRAGMENTS) | st.text(max_size=4), max_size=30).map("".join)))
def test_hostile_yaml_text_loads_or_gets_one_line(texts):
    for text in texts:
        _refused_or_loaded(_text_then_scenario, text)


@settings(max_examples=EXAMPLES["bytes"], **FUZZ)
@given(batches(st.binary(max_size=200)))
def test_raw_bytes_files_load_or_get_one_line(tmp_path, blobs):
    path = tmp_path / "fuzz.yaml"
    for data in blobs:
        path.write_bytes(data)
        _refused_or_loaded(load_scenario, path)


assignment_lists = st.lists(st.tuples(st.sampled_from(KEY_PATHS) | st.text(max_size=10),
                                      st.sampled_from(["=", "", "=="]),
                                      st.sampled_from(FRAGMENTS) | values.map(lambda v: yaml.safe_dump(v).strip())
                                      | st.text(max_size=10)), min_size=1, max_size=3)


@settings(max_examples=EXAMPLES["set"], **FUZZ)
@given(batches(assignment_lists))
def test_set_assignments_apply_or_get_one_line(batch):
    def load(assignments) -> None:
        raw = copy.deepcopy(BASE)
        for path, eq, value in assignments:
            raw = apply_set(raw, f"{path}{eq}{value}", "fuzz.yaml")
        parse_scenario(raw, "fuzz.yaml")

    for assignments in batch:
        _refused_or_loaded(load, assignments)


axis_keys = st.sampled_from(["plant.overrides.Dp", "controller.pitch.k1", "seed", "plant.initial.pitch_deg",
                             "controller.pitch.k1,controller.yaw.k1", "duration", "nonsense.key", ""])


@st.composite
def sweep_documents(draw) -> dict:
    doc = {"name": draw(st.sampled_from(["s", "", "../x"])), "scenario": draw(st.just(BASE) | mutated_scenarios())}
    if draw(st.booleans()):
        doc["grid"] = draw(st.dictionaries(axis_keys, st.lists(scalars, max_size=2) | scalars, max_size=2))
    if draw(st.booleans()):
        dist = st.fixed_dictionaries({"uniform": st.lists(finite | scalars, max_size=3)}) | \
            st.fixed_dictionaries({"normal": st.lists(finite | scalars, max_size=3)}) | values
        doc["random"] = {"seed": draw(scalars), "axes": draw(st.dictionaries(axis_keys, dist, max_size=2))}
    if draw(st.booleans()):
        doc["trials"] = draw(st.integers(-1, 2) | scalars)
    if draw(st.booleans()):
        doc[draw(st.sampled_from(["set", "base", "extra", "scenario"]))] = draw(values)
    return doc


@settings(max_examples=EXAMPLES["sweep"], **FUZZ)
@given(batches(sweep_documents()))
def test_sweep_files_load_or_get_one_line(tmp_path, docs):
    path = tmp_path / "sweep.yaml"
    for doc in docs:
        path.write_text(yaml.safe_dump(doc))
        _refused_or_loaded(load_sweep, path)


@st.composite
def compare_documents(draw) -> dict:
    controllers = draw(st.dictionaries(st.sampled_from(["a", "b", "bad label", ""]),
                                       st.fixed_dictionaries({"type": st.sampled_from(["sta3", "pd", "sta", "x"])})
                                       | values, max_size=2))
    doc = {"name": "c", "base": draw(st.just(BASE) | mutated_scenarios() | st.sampled_from(["missing.yaml", "."])
                                     | values),
           "controllers": controllers}
    if draw(st.booleans()):
        doc["trials"] = draw(st.integers(-1, 3) | scalars)
    if draw(st.booleans()):
        doc["spectrum"] = draw(st.fixed_dictionaries({"min_hz": scalars, "max_hz": scalars}) | values)
    return doc


@settings(max_examples=EXAMPLES["compare"], **FUZZ)
@given(batches(compare_documents()))
def test_compare_files_load_or_get_one_line(tmp_path, docs):
    path = tmp_path / "compare.yaml"
    for doc in docs:
        path.write_text(yaml.safe_dump(doc))
        _refused_or_loaded(load_compare, path)


def test_the_fuzz_budget_is_at_least_ten_thousand_documents():
    """The examples above times their batch size add up to the issue's 10,000 documents."""
    tests = {"scenario": test_mutated_scenarios_load_or_get_one_line, "text": test_hostile_yaml_text_loads_or_gets_one_line,
             "bytes": test_raw_bytes_files_load_or_get_one_line, "set": test_set_assignments_apply_or_get_one_line,
             "sweep": test_sweep_files_load_or_get_one_line, "compare": test_compare_files_load_or_get_one_line}
    for kind, test in tests.items():  # the settings in force are the declared ones
        assert test._hypothesis_internal_use_settings.max_examples == EXAMPLES[kind]
    assert sum(EXAMPLES.values()) * BATCH >= 10_000
