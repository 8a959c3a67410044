"""The registry of the networks' tasks on the shared training loop (:mod:`blade.training.loop`): ``tz`` (F^Tz),
``pose`` (F^pose; ``POSE`` loads configs and builds models, training binds a body model).

Tasks are looked up by name (``get_task``); a training preset belongs to the task its name
starts with (``tz-cpu`` -> ``tz``).
"""
from __future__ import annotations

import importlib

from bedlamcc.errors import ConfigError
from blade.training.task import Task

TASK_MODULES = {"tz": ("blade.tz.task", "TZ"), "pose": ("blade.pose.task", "POSE"),
                "lifter": ("blade.pose.lift.task", "LIFTER"), "keypoints": ("blade.keypoints.task", "KEYPOINTS"),
                "tzjoints": ("blade.pose.lift.depth", "TZ_JOINTS")}
"""Task name -> (module, attribute) of its task object, imported on first use."""

__all__ = ["TASK_MODULES", "Task", "get_task", "task_for_preset"]


def get_task(name: str) -> Task:
    """The task object called ``name``; ConfigError listing the known ones otherwise."""
    if name not in TASK_MODULES:
        raise ConfigError(f"unknown task {name!r}; known tasks: {sorted(TASK_MODULES)}")
    module, attribute = TASK_MODULES[name]
    return getattr(importlib.import_module(module), attribute)


def task_for_preset(preset: str) -> Task:
    """The task of a training preset, from the part of its name before the first '-'."""
    return get_task(preset.split("-", 1)[0])
