"""Physical bounds on every number of the dataset config (``bedlamcc.config.bounds``).

Every number has a declared finite range with a unit and a reason (a field added without one
fails here); each range is enforced at both ends with one line naming the key, the value, the
range and the reason; relations between keys are refused the same way; through the CLI the
cases of issue #31 exit with code 2, one line, no traceback. No Blender.
"""
import copy
import math

import pytest

from bedlamcc.cli import main as bedlamcc_main
from bedlamcc.config.base import validate_model
from bedlamcc.config.bounds import Limit, numbers
from bedlamcc.config.dataset import ConfigError, DatasetConfig, config_record, load_config

NUMBERS = list(numbers(DatasetConfig))
QUICKSTART = config_record(load_config("quickstart"))


def test_every_number_of_the_config_has_a_finite_range_and_a_reason():
    assert len(NUMBERS) > 60  # the walk reaches nested sections, pairs and mappings
    unbounded = [key for key, limit in NUMBERS if limit is None]
    assert unbounded == [], f"numbers without a Limit from bedlamcc.config.bounds: {unbounded}"
    for key, limit in NUMBERS:
        assert isinstance(limit, Limit) and math.isfinite(limit.low) and math.isfinite(limit.high), key
        assert limit.low < limit.high and limit.reason, key


def _with(key: str, value) -> tuple[dict, str]:
    """Quickstart's resolved config with ``value`` at ``key`` (``*``: the mapping's first key);
    a pair element gets the other end of its range beside it, an element of a longer tuple
    (the lens polynomial) the tuple's other values. Returns (data, the key set)."""
    return _set(copy.deepcopy(QUICKSTART), key, value)


def _set(data: dict, key: str, value) -> tuple[dict, str]:
    *parents, last = key.split(".")
    node = data
    for part in parents[:-1] if last.isdigit() or last == "*" else parents:
        node = node[part]
    if last == "*":
        last = next(iter(node[parents[-1]]))
        node[parents[-1]][last] = value
        return data, ".".join([*parents, last])
    if last.isdigit():
        limit = dict(NUMBERS)[key]
        values = list(node[parents[-1]])
        if len(values) == 2:  # a [low, high] range: the other end of the limit beside it
            values = [limit.low, limit.high]
        values[int(last)] = value
        node[parents[-1]] = values
        return data, key
    node[last] = value
    return data, key


@pytest.mark.parametrize("side", ["above", "below"])
@pytest.mark.parametrize("key, limit", NUMBERS, ids=[key for key, _ in NUMBERS])
def test_each_bound_is_enforced_with_key_value_range_and_reason(key, limit, side):
    step = 1 if isinstance(limit.high, int) else 1.0
    value = limit.high + step if side == "above" else limit.low - step
    data, where = _with(key, value)
    with pytest.raises(ConfigError) as info:
        validate_model(DatasetConfig, data, "test.yaml")
    message = str(info.value)
    assert "\n" not in message
    assert message.startswith(f"test.yaml: {where}: ") and f"(got {value!r})" in message
    assert limit.describe() in message


def test_the_ends_of_each_range_are_allowed():
    base = copy.deepcopy(QUICKSTART)  # room for the relations: clearance < distance, few shards
    base["camera"]["min_clearance"], base["shard_size"] = 0.0, 100_000
    for key, limit in NUMBERS:
        if key.startswith(("splits.", "camera.min_clearance")):
            continue  # relations: the fractions sum to 1, holdout < identities, clearance < distance
        for value in (limit.low, limit.high):
            validate_model(DatasetConfig, _set(copy.deepcopy(base), key, value)[0], "test.yaml")


def error_of(*overrides, preset="quickstart") -> str:
    with pytest.raises(ConfigError) as info:
        load_config(preset, list(overrides))
    return str(info.value)


def test_a_clearance_no_drawn_distance_can_give_is_one_line():
    message = error_of("camera.min_clearance=0.3")
    assert "\n" not in message
    assert "camera: min_clearance (0.3 m) must be below the nearest camera distance drawn (0.3 m" in message
    message = error_of("camera.distance.kind=uniform", "camera.distance.uniform=[2, 3]", "camera.min_clearance=2")
    assert "(2 m, the low end of distance.uniform)" in message


def test_a_band_drawn_with_probability_zero_does_not_limit_the_clearance():
    cfg = load_config("far-study", ["camera.min_clearance=0.5"])  # near_fraction 0: every camera 1.2-10 m
    assert cfg.camera.min_clearance == 0.5
    assert "(1.2 m" in error_of("camera.min_clearance=1.2", preset="far-study")


def test_a_reversed_band_is_one_line():
    message = error_of("camera.distance.near=[1.2, 0.3]")
    assert "camera.distance.near: range must be [low, high] with low <= high" in message and "\n" not in message


@pytest.mark.parametrize("override, key, words", [
    ("camera.min_clearance=1.0e+308", "camera.min_clearance", "allowed [0, 5] m"),
    ("camera.distance.near=[1, 1.0e+308]", "camera.distance.near.1", "allowed [0.05, 100] m"),
    ("camera.azimuth_deg=[0, 1.0e+11]", "camera.azimuth_deg.1", "allowed [-720, 720] deg"),
    ("lighting.sun.yaw_deg=[-1.0e+11, 0]", "lighting.sun.yaw_deg.0", "allowed [-720, 720] deg"),
    ("render.restart_every=100000000000", "render.restart_every", "allowed [1, 10000000] samples"),
    ("splits.identities=9000000000000000000", "splits.identities", "allowed [0, 10000000] identities"),
    ("camera.min_clearance=0.5", "camera: min_clearance (0.5 m)", "must be below the nearest"),
])
def test_issue_31_cases_through_the_cli(capsys, tmp_path, override, key, words):
    args = ["generate", "--config", "quickstart", "--set", override, "--out", str(tmp_path / "out"),
            "--quiet", "--dry-run", "--measure", "none"]
    assert bedlamcc_main(args) == 2
    err = capsys.readouterr().err
    assert "Traceback" not in err and len(err.strip().splitlines()) == 1, err
    assert err.startswith("bedlamcc generate: error: ") and f": {key}" in err and words in err
    assert not (tmp_path / "out").exists()
