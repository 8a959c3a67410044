"""``bedlamcc scene``: build the base scene around a sampled body and save it as a .blend."""
from __future__ import annotations

from pathlib import Path

from bedlamcc.config import DatasetConfig
from bedlamcc.render.shard_job import process_state, quiet_stdout
from bedlamcc.render.scene import save_blend
from bedlamcc.spec import make_spec, place_camera


def save_base_scene(cfg: DatasetConfig, out: Path) -> None:
    """The scene as the renderer sets it up for sample 0 (body, camera, lights, materials)."""
    state = process_state(cfg)
    body_model, renderer = state["body_model"], state["renderer"]
    spec = make_spec(cfg, 0, body_model, sorted(state["hdris"]), sorted(state["textures"]))
    mesh = body_model.mesh(spec.body)
    pose = place_camera(cfg, spec.camera, mesh, lambda point: 1.0)
    renderer.set_body(mesh.vertices)
    renderer.set_camera(pose.labels)
    renderer.set_lighting(spec.lighting)
    renderer.set_appearance(spec.appearance)
    with quiet_stdout():
        save_blend(out)
