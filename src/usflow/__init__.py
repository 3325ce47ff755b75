"""usflow: robotic ultrasound AI — registration, synthesis, segmentation and scanning.

Public API (short on purpose): the flow convention (:mod:`usflow.flow`) and dataset helpers.
"""

from usflow.flow import compose, flow_to_color, jacobian_determinant, relative_flow, warp

__all__ = ["warp", "compose", "relative_flow", "jacobian_determinant", "flow_to_color"]
__version__ = "0.1.0"
