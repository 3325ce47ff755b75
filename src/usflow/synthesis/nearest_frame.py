"""The trivial reference row of synthesis tables: the nearest real frame, the pair's deformed (10 N) image and mask
themselves at every force. A generator that does not beat it has not modelled the compression."""

from __future__ import annotations

from collections.abc import Sequence

import torch

from usflow.synthesis.location import ForcePair, Synthesis

__all__ = ["NearestRealFrame"]


class NearestRealFrame:
    """``generate(pair, forces)`` → the pair's deformed image (and mask, and flow) repeated at each force."""

    name = "nearest_real_frame"

    def generate(self, pair: ForcePair, forces: Sequence[float] | torch.Tensor) -> Synthesis:
        forces = torch.as_tensor(forces, dtype=torch.float32).reshape(-1)
        n = len(forces)
        masks = None if pair.deformed_mask is None else pair.deformed_mask[None].expand(n, -1, -1).clone()
        return Synthesis(forces=forces, images=pair.deformed.float()[None].expand(n, -1, -1, -1).clone(),
                         flows=pair.flow.float()[None].expand(n, -1, -1, -1).clone(), masks=masks)
