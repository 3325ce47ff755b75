"""usflow: ultrasound registration research — U-RAFT, classical baselines and pipelines, the phantom
simulator, force-conditioned image synthesis (:mod:`usflow.synthesis`), the dataset format and robot scanning
control, and vessel segmentation with force-aware augmentation.

Public API (short on purpose): registration (:func:`register`, and of a video to one frame
:func:`register_sequence` / :class:`StreamingRegistrar`), vessel segmentation (:func:`segment`) and the flow
convention (:mod:`usflow.flow`).
"""

from usflow.flow import compose, flow_to_color, jacobian_determinant, relative_flow, warp
from usflow.registration import register, register_batch
from usflow.streaming import StreamingRegistrar, register_sequence

__all__ = ["register", "register_batch", "register_sequence", "segment", "segment_batch", "StreamingRegistrar", "warp", "compose", "relative_flow", "jacobian_determinant", "flow_to_color"]
__version__ = "0.1.0"


def __getattr__(name: str):
    """:func:`segment` and :func:`segment_batch` import MONAI (seconds) on first use, not with the package."""
    if name in ("segment", "segment_batch"):
        from usflow import segmentation

        return getattr(segmentation, name)
    raise AttributeError(f"module 'usflow' has no attribute {name!r}")
