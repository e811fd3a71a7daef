"""Bit identity: the same seeds give the same arrays as the committed golden, stage by stage
(sampling, labels, images, objects, model outputs, planning, evaluation, training, the toy).

The golden is tests/golden/golden.json, written by `python tests/golden/make_golden.py`. When an
output changes on purpose (a simulation change relabels grasps, for instance), rerun that script
and commit the new golden with the change; the failing test names the stage that changed. On a
platform other than the golden's (another machine, CPU model or numerical library version) the
tests skip, saying which: float results may differ there in the last bit."""

from __future__ import annotations

import importlib.util
import json
from pathlib import Path

import pytest

GOLDEN_DIR = Path(__file__).resolve().parent / "golden"
REGENERATE = "if the change is intended, regenerate the golden: python tests/golden/make_golden.py"


def _make_golden():
    spec = importlib.util.spec_from_file_location("make_golden", GOLDEN_DIR / "make_golden.py")
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


make_golden = _make_golden()
GOLDEN = json.loads((GOLDEN_DIR / "golden.json").read_text())


def _skip_unless_golden_platform(keys_ignored: tuple[str, ...] = ()) -> None:
    here = {k: v for k, v in make_golden.fingerprint().items() if k not in keys_ignored}
    there = {k: v for k, v in GOLDEN["platform"].items() if k not in keys_ignored}
    if here != there:
        pytest.skip(f"the golden was made on {there}, this is {here}")


@pytest.fixture(scope="module")
def fresh(tmp_path_factory):
    """Every stage's hashes, made here. The Rust core's and numpy's stages (dataset, API) hold on
    any CPU model; torch's (model, planning, training, toy) only on the golden's CPU model."""
    _skip_unless_golden_platform(keys_ignored=("cpu",))
    return make_golden.compute(tmp_path_factory.mktemp("golden"))


@pytest.fixture
def torch_fresh(fresh):
    _skip_unless_golden_platform()
    return fresh


def _differences(got, want, path=""):
    """The paths at which two nested dicts / lists differ."""
    if isinstance(want, dict) and isinstance(got, dict):
        keys = sorted(set(got) | set(want))
        return [d for k in keys for d in _differences(got.get(k), want.get(k), f"{path}/{k}")]
    if isinstance(want, list) and isinstance(got, list) and len(got) == len(want):
        return [d for i, (g, w) in enumerate(zip(got, want, strict=True)) for d in _differences(g, w, f"{path}[{i}]")]
    return [] if got == want else [path or "/"]


def _check(got, want, what: str) -> None:
    diff = _differences(got, want)
    assert not diff, f"{what} changed at {diff[:8]}; {REGENERATE}"


@pytest.mark.parametrize("stage", ["sampling", "images", "object"])
def test_a_generated_dataset_is_bit_identical(fresh, stage):
    got, want = fresh["dataset"], GOLDEN["dataset"]
    assert sorted(got) == sorted(want), "other shards"
    _check(
        {k: v[stage] for k, v in got.items() if k != "manifest"},
        {k: v[stage] for k, v in want.items() if k != "manifest"},
        f"the dataset's {stage}",
    )


def test_a_generated_dataset_has_the_same_labels_and_records(fresh):
    got, want = fresh["dataset"], GOLDEN["dataset"]
    strip = ("sampling", "images", "object")
    _check(
        {k: v if k == "manifest" else {s: x for s, x in v.items() if s not in strip} for k, v in got.items()},
        {k: v if k == "manifest" else {s: x for s, x in v.items() if s not in strip} for k, v in want.items()},
        "the dataset's labels, attributes or manifest",
    )


@pytest.mark.parametrize("stage", ["sampling", "labels", "procedural", "images"])
def test_the_api_is_bit_identical(fresh, stage):
    _check(fresh["api"][stage], GOLDEN["api"][stage], f"the API's {stage}")


@pytest.mark.parametrize(
    "part",
    [
        "shipped_model_logits",
        "plans",
        "robust_after_shakes",
        "planning_problems",
        "classifier_splits",
        "table_i",
        "dataset_splits",
        "training",
    ],
)
def test_model_planning_and_evaluation_are_bit_identical(torch_fresh, part):
    _check(torch_fresh["model"][part], GOLDEN["model"][part], part)


def test_the_toy_network_is_bit_identical(torch_fresh):
    _check(torch_fresh["toy"], GOLDEN["toy"], "the toy network")
