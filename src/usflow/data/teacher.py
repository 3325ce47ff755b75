"""Teacher flows for distillation: a slower registrar's flows of the training pairs, as pseudo-labels.

In the style of SMURF (Stone et al., CVPR 2021): a teacher registers each *whole* training pair, and the
network, trained on random crops, is asked for the teacher's flow there (``teacher_weight`` of
:class:`usflow.losses.registration.UnsupervisedRegistrationLoss`). The teacher sees the full image, so near a
crop's border, and where tissue enters the crop, its flow still says where the tissue went. The teacher is
any :class:`~usflow.baselines.base.Registrar` (a classical method, a pipeline, a trained network) chosen
without ground truth; the labels are its output, never the simulator's ground truth.

Where the teacher is not to be trusted, its label is masked (``teacher_valid`` False):

* the pair's forward flow ``u`` and the swapped pair's ``v`` disagree — the forward-backward test of UnFlow
  (Meister et al., AAAI 2018), ``‖u + v(x + u)‖² > FB_RELATIVE (‖u‖² + ‖v(x + u)‖²) + FB_ABSOLUTE_PX2``, with
  their constants — occlusions, tissue entering from below, and speckle fits;
* the source ``x + u(x)`` lies outside the reference image (nothing there to match).
"""

from __future__ import annotations

import torch
from torch.utils.data import Dataset
from tqdm.auto import tqdm

from usflow.baselines.base import Registrar
from usflow.flow import compose, source_inside

__all__ = ["FB_RELATIVE", "FB_ABSOLUTE_PX2", "consistent_pixels", "teacher_labels"]

FB_RELATIVE = 0.01  # UnFlow's forward-backward constants, fixed in advance
FB_ABSOLUTE_PX2 = 0.5


def consistent_pixels(forward: torch.Tensor, backward: torch.Tensor) -> torch.Tensor:
    """``(B, H, W)`` bool: pixels where the forward flow ``(B, 2, H, W)`` and the swapped pair's flow agree (module
    docstring) and the forward source lies inside the image."""
    round_trip = compose(backward, forward)  # u(x) + v(x + u(x))
    back_at_source = round_trip - forward
    mismatch = round_trip.square().sum(dim=1)
    scale = forward.square().sum(dim=1) + back_at_source.square().sum(dim=1)
    return (mismatch <= FB_RELATIVE * scale + FB_ABSOLUTE_PX2) & source_inside(forward)


@torch.no_grad()
def teacher_labels(pairs: Dataset, teacher: Registrar, *, progress: bool = True) -> list[dict[str, torch.Tensor]]:
    """Per pair of ``pairs`` (items with ``reference``, ``deformed`` ``(1, H, W)``, whole images): ``teacher_flow``
    ``(2, H, W)`` float32, the teacher's flow, and ``teacher_valid`` ``(H, W)`` bool (:func:`consistent_pixels`);
    ``teacher_flow_swapped`` and ``teacher_valid_swapped``, the same for the swapped pair (reference registered onto
    deformed), which :class:`usflow.data.datasets.RandomPairSwap` uses."""
    labels = []
    teacher = teacher.eval()
    for index in tqdm(range(len(pairs)), desc=f"teacher flows ({type(teacher).__name__})", disable=not progress):
        item = pairs[index]
        reference, deformed = item["reference"][None], item["deformed"][None]
        forward, backward = teacher(deformed, reference), teacher(reference, deformed)
        labels.append({
            "teacher_flow": forward[0].float(), "teacher_valid": consistent_pixels(forward, backward)[0],
            "teacher_flow_swapped": backward[0].float(), "teacher_valid_swapped": consistent_pixels(backward, forward)[0],
        })
    return labels
