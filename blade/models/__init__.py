"""Networks of BLADE: F^Tz (pelvis depth) and its pretrained-weight loading."""
from blade.models.tz_net import TzNet, build_tz_net

__all__ = ["TzNet", "build_tz_net"]
