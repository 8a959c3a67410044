"""BLADE: pelvis-depth and pose networks, camera solver, metrics (see README and docs/CONTRACTS.md).

Public API (imported lazily: ``import blade`` loads no torch until a name is used)::

    inputs = blade.camera_inputs(sample)          # a bedlamcc.iter_samples sample
    camera = blade.fit_camera(inputs["vertices_rel"], faces, inputs["mask"], inputs["tz"])
    camera.f_px, camera.T, camera.iou

    result = blade.Predictor(tz=TZ_CHECKPOINT, pose=POSE_CHECKPOINT).predict("photo.jpg")
    result.K, result.T, result.vertices_cam, result.to_json()   # a blade.Prediction

``fit_camera`` is ``blade.camera.solve_camera`` (the package attribute ``solve_camera`` is the
``blade.solve_camera`` module, which solves a whole dataset split: ``solve_dataset``).
Training and evaluation run from the command line or ``blade.train_tz.train_tz`` /
``blade.eval_tz.eval_tz`` (their modules carry the same names, so they are not listed here).
"""
from bedlamcc._lazy import lazy_getattr

_PUBLIC = {
    "fit_camera": "blade.camera", "CameraSolution": "blade.camera",
    "camera_inputs": "blade.solve_camera", "solve_dataset": "blade.solve_camera",
    "ShardSource": "blade.data", "TzStream": "blade.data", "make_loader": "blade.data",
    "make_example": "blade.data", "DataConfig": "blade.train_config", "TrainConfig": "blade.train_config",
    "TzPredictor": "blade.tz_source",
    "Predictor": "blade.wild.predictor", "Prediction": "blade.wild.predictor",
    "evaluate": "blade.evaluation.pipeline",
    "load_trained_model": "blade.checkpoint",
    "depth_error": "blade.metrics", "inverse_depth_error": "blade.metrics",
    "focal_error": "blade.metrics", "translation_xy_error": "blade.metrics",
    "mask_iou_percent": "blade.metrics",
    "constant_focal_camera": "blade.baselines", "zolly_camera": "blade.baselines",
    "cliff_camera": "blade.baselines",
}
__all__ = list(_PUBLIC)
__getattr__ = lazy_getattr(__name__, _PUBLIC, {"fit_camera": "solve_camera"})


def __dir__() -> list[str]:
    return sorted(__all__)
