# Curved-needle insertion: an echogenic needle entering at 30-60°, straight or pre-bent (small / medium / large
# curvature), advancing over 50-80 frames and dragging the tissue (src/usflow/sim/needle.py); no probe force.
# Angle, curvature class and frame count are drawn per sequence; fix them here, e.g. sequence_kwargs.curvature=large.
kind: needle
sequence_kwargs:
  frame_rate_hz: 10.0
