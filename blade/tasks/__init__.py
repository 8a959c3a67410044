"""The networks' tasks on the shared training loop (:mod:`blade.training`): ``tz`` (F^Tz)."""
from blade.tasks.base import Task

__all__ = ["Task"]
