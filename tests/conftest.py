"""Session-wide fixtures shared by all test modules.

- ``anny_model``: the one Anny body model of the session (default ``BodyConfig``). Its first
  construction on a machine builds Anny's cache under ``ANNY_CACHE_DIR`` (~20 s, ~800 MB; bedlamcc.bodies.anny_cache);
  afterwards it loads in about a second.
- ``smplx_model_file``: a synthetic SMPL-X-format npz (~660 vertices, 55 joints) in a temp dir.
- ``smplx_model``: the SMPL-X backend built on that file.
- ``tiny_dataset``, ``tiny_models``: a real Blender render and networks trained on it; every
  test using them is marked ``render`` (and skipped without bpy), so ``make test-fast``
  (``-m "not render and not slow"``) never waits for Blender.
"""

from __future__ import annotations

import subprocess
import sys

import pytest

from bedlamcc.bodies import BodyConfig, make_body_model
from bedlamcc.bodies.synthetic_smplx import write_synthetic_smplx

RENDERING_FIXTURES = {"tiny_dataset", "tiny_models"}
STEP = "checkpoints/step_00000002.pt"
"""The tiny models' checkpoint (two steps)."""


def pytest_configure(config):
    """Under pytest-xdist (``make test`` runs ``-n``), the controller builds Anny's cache once,
    in a subprocess, before the workers start: two workers building it at once would each
    write the same ~800 MB files, and one could read the other's half-written file."""
    if getattr(config, "workerinput", None) is None and getattr(config.option, "numprocesses", None):
        subprocess.run([sys.executable, "-c", "from bedlamcc.bodies.anny_backend import load_anny; load_anny()"],
                       check=True)


@pytest.hookimpl(tryfirst=True)
def pytest_collection_modifyitems(config, items):
    """Mark every test that asks for a rendered dataset as ``render`` (before ``-m`` selects)."""
    from tests.helpers import requires_bpy

    for item in items:
        if RENDERING_FIXTURES & set(getattr(item, "fixturenames", ())):
            item.add_marker(pytest.mark.render)
            item.add_marker(requires_bpy)


@pytest.fixture(scope="session")
def anny_model():
    return make_body_model(BodyConfig())


@pytest.fixture(scope="session")
def smplx_model_file(tmp_path_factory):
    return write_synthetic_smplx(tmp_path_factory.mktemp("smplx") / "SMPLX_NEUTRAL.npz")


@pytest.fixture(scope="session")
def smplx_model(smplx_model_file):
    return make_body_model(BodyConfig(model="smplx", smplx={"model_path": smplx_model_file}))


@pytest.fixture(scope="session")
def tiny_dataset(tmp_path_factory):
    """A real generated dataset (tests.helpers.TINY_RENDER on the quickstart preset), rendered
    once per session (tests.helpers.built_once)."""
    from tests.helpers import built_once

    def render(folder):
        from bedlamcc.config.dataset import load_config
        from bedlamcc.generation import generate
        from tests.helpers import TINY_RENDER

        summary = generate(load_config("quickstart", TINY_RENDER), folder / "tiny", workers=1, show_progress=False)
        assert summary.manifest is not None

    return built_once(tmp_path_factory, "render", render) / "tiny"


@pytest.fixture(scope="session")
def tiny_models(tiny_dataset, tmp_path_factory):
    """F^Tz, a base F^pose and a control F^pose (tiny presets), each trained two steps on
    ``tiny_dataset``, a base and a control lifter and Tz from the joints (two steps on drawn
    examples): paths of their checkpoints under "tz", "base", "pose", "lifter_base", "lifter",
    "tz_joints"."""
    from tests.helpers import built_once

    def train(root):
        from blade.cli import main as blade_main

        common = ["--data", str(tiny_dataset), "--set", "steps=2", "--set", "checkpoint_every=2"]
        assert blade_main(["train-tz", "--config", "tz-tiny", "--out", str(root / "tz"), *common]) == 0
        assert blade_main(["train-pose", "--config", "pose-tiny", "--out", str(root / "base"), *common]) == 0
        base = root / "base" / STEP
        assert blade_main(["train-pose", "--config", "pose-tiny", "--out", str(root / "control"), *common,
                           "--set", "stage=control", "--set", f"base_checkpoint={base}"]) == 0
        lifter = ["--config", "lifter-tiny", "--set", "steps=2"]
        assert blade_main(["train-lifter", *lifter, "--out", str(root / "lifter-base")]) == 0
        lifter_base = root / "lifter-base" / STEP
        assert blade_main(["train-lifter", *lifter, "--out", str(root / "lifter"), "--set", "stage=control",
                           "--set", f"base_checkpoint={lifter_base}"]) == 0
        assert blade_main(["train-tz-joints", "--config", "tzjoints-tiny", "--set", "steps=2",
                           "--out", str(root / "tz-joints")]) == 0

    root = built_once(tmp_path_factory, "models", train)
    return {"tz": root / "tz" / STEP, "base": root / "base" / STEP, "pose": root / "control" / STEP,
            "lifter_base": root / "lifter-base" / STEP, "lifter": root / "lifter" / STEP,
            "tz_joints": root / "tz-joints" / STEP}
