"""The flow convention of usflow, in one place.

A flow (displacement field) ``u`` relates a reference image ``I_r`` and a deformed image ``I_d``:

    I_d(x) ≈ I_r(x + u(x))

i.e. the deformed image is the reference *backward-warped* by ``u``. Layouts:

* numpy: ``(H, W, 2)``, float32;
* torch: ``(2, H, W)`` or batched ``(B, 2, H, W)``.

Channel 0 is dx (columns, to the right), channel 1 is dy (rows, downwards), both in pixels.
RAFT's ``flow(image1=I_d, image2=I_r)`` has exactly this meaning. Libraries ordering (dy, dx)
(VoxelMorph, MONAI) need a channel swap at the boundary.

Every module of usflow (simulator ground truth, losses, baselines, metrics) uses the functions
below; none re-implements the warp.
"""

from __future__ import annotations

from typing import Literal, overload

import numpy as np
import torch
import torch.nn.functional as F

WarpMode = Literal["bilinear", "nearest"]

__all__ = [
    "warp",
    "compose",
    "relative_flow",
    "jacobian_determinant",
    "source_inside",
    "flow_to_color",
    "flow_to_torch",
    "flow_to_numpy",
    "identity_grid",
]


def flow_to_torch(flow: np.ndarray) -> torch.Tensor:
    """``(H, W, 2)`` or ``(B, H, W, 2)`` numpy flow → ``(2, H, W)`` or ``(B, 2, H, W)`` float32 tensor."""
    _check_numpy_flow(flow, "flow", allow_batch=True)
    t = torch.from_numpy(np.ascontiguousarray(flow, dtype=np.float32))
    return t.permute(2, 0, 1).contiguous() if t.ndim == 3 else t.permute(0, 3, 1, 2).contiguous()


def flow_to_numpy(flow: torch.Tensor) -> np.ndarray:
    """``(2, H, W)`` or ``(B, 2, H, W)`` tensor → ``(H, W, 2)`` or ``(B, H, W, 2)`` float32 numpy."""
    _check_torch_flow(flow, "flow")
    f = flow.detach().to("cpu", torch.float32)
    f = f.permute(1, 2, 0) if f.ndim == 3 else f.permute(0, 2, 3, 1)
    return np.ascontiguousarray(f.numpy())


def identity_grid(height: int, width: int, *, device=None, dtype=torch.float32) -> torch.Tensor:
    """Pixel coordinates ``(2, H, W)``: channel 0 = x (column), channel 1 = y (row)."""
    ys, xs = torch.meshgrid(
        torch.arange(height, device=device, dtype=dtype),
        torch.arange(width, device=device, dtype=dtype),
        indexing="ij",
    )
    return torch.stack((xs, ys))


@overload
def warp(image: np.ndarray, flow: np.ndarray, mode: WarpMode = ...) -> np.ndarray: ...
@overload
def warp(image: torch.Tensor, flow: torch.Tensor, mode: WarpMode = ...) -> torch.Tensor: ...


def warp(image, flow, mode: WarpMode = "bilinear"):
    """Backward-warp ``image`` by ``flow``: ``out(x) = image(x + flow(x))``, border padding.

    numpy: ``image`` ``(H, W)`` or ``(H, W, C)``, ``flow`` ``(H, W, 2)``; returns the image's
    layout, float32 (bilinear) or the input dtype (nearest, for label masks).
    torch: ``image`` ``(C, H, W)`` or ``(B, C, H, W)``, ``flow`` ``(2, H, W)`` or ``(B, 2, H, W)``;
    differentiable in both arguments (bilinear). This is the spatial transformer of U-RAFT.
    """
    if mode not in ("bilinear", "nearest"):
        raise ValueError(f"warp: mode must be 'bilinear' or 'nearest', got {mode!r}")
    if isinstance(image, np.ndarray) and isinstance(flow, np.ndarray):
        return _warp_numpy(image, flow, mode)
    if isinstance(image, torch.Tensor) and isinstance(flow, torch.Tensor):
        return _warp_torch(image, flow, mode)
    raise TypeError(
        "warp: image and flow must both be numpy arrays or both torch tensors, "
        f"got {type(image).__name__} and {type(flow).__name__}"
    )


def _warp_torch(image: torch.Tensor, flow: torch.Tensor, mode: WarpMode) -> torch.Tensor:
    _check_torch_flow(flow, "flow")
    unbatched = flow.ndim == 3
    if unbatched:
        if image.ndim != 3:
            raise ValueError(f"warp: flow (2, H, W) needs image (C, H, W), got image shape {tuple(image.shape)}")
        image, flow = image[None], flow[None]
    if image.ndim != 4 or image.shape[0] != flow.shape[0] or image.shape[-2:] != flow.shape[-2:]:
        raise ValueError(
            f"warp: image {tuple(image.shape)} and flow {tuple(flow.shape)} must be (B, C, H, W) and "
            "(B, 2, H, W) with the same B, H, W"
        )
    _, _, h, w = flow.shape
    coords = identity_grid(h, w, device=flow.device, dtype=flow.dtype)[None] + flow
    # grid_sample wants (B, H, W, 2) in [-1, 1], x first; align_corners=True maps -1/1 to pixel centres 0 and W-1.
    gx = 2.0 * coords[:, 0] / max(w - 1, 1) - 1.0
    gy = 2.0 * coords[:, 1] / max(h - 1, 1) - 1.0
    grid = torch.stack((gx, gy), dim=-1)
    src = image if image.is_floating_point() else image.to(flow.dtype)
    out = F.grid_sample(src, grid.to(src.dtype), mode=mode, padding_mode="border", align_corners=True)
    if mode == "nearest" and not image.is_floating_point():
        out = out.round().to(image.dtype)
    return out[0] if unbatched else out


def _warp_numpy(image: np.ndarray, flow: np.ndarray, mode: WarpMode) -> np.ndarray:
    _check_numpy_flow(flow, "flow")
    if image.ndim not in (2, 3) or image.shape[:2] != flow.shape[:2]:
        raise ValueError(
            f"warp: image {image.shape} must be (H, W) or (H, W, C) with the flow's H, W {flow.shape[:2]}"
        )
    img = torch.from_numpy(np.ascontiguousarray(image, dtype=np.float32))
    img = img[None] if image.ndim == 2 else img.permute(2, 0, 1)
    out = _warp_torch(img, flow_to_torch(flow), mode)
    out = out[0] if image.ndim == 2 else out.permute(1, 2, 0)
    arr = out.numpy()
    if mode == "nearest":
        return np.rint(arr).astype(image.dtype) if not np.issubdtype(image.dtype, np.floating) else arr
    return np.ascontiguousarray(arr, dtype=np.float32)


def compose(first, second):
    """Flow of two registrations in a row.

    If ``I_1(x) = I_0(x + first(x))`` and ``I_2(x) = I_1(x + second(x))`` then
    ``I_2(x) = I_0(x + compose(first, second)(x))`` with ``compose = second + warp(first, second)``.
    Same layouts as :func:`warp` (numpy ``(H, W, 2)`` or torch ``(B, 2, H, W)`` / ``(2, H, W)``).
    """
    return second + warp(first, second)


def relative_flow(flow_a: np.ndarray, flow_b: np.ndarray, *, n_iter: int = 30) -> np.ndarray:
    """Flow from image A to image B when both are known from a common frame 0.

    Given ``I_a(x) = I_0(x + a(x))`` and ``I_b(x) = I_0(x + b(x))`` (numpy ``(H, W, 2)``), returns
    ``v`` with ``I_b(x) ≈ I_a(x + v(x))``, i.e. ``b = compose(a, v)``. Solved by the fixed-point
    iteration ``v ← b − warp(a, v)``, which converges for smooth, non-folding ``a``.
    """
    v = flow_b - flow_a
    for _ in range(n_iter):
        v = flow_b - warp(flow_a, v)
    return v


def jacobian_determinant(flow):
    """Determinant of the Jacobian of ``x ↦ x + u(x)``, central differences (one-sided at borders).

    numpy ``(H, W, 2)`` → ``(H, W)``; torch ``(B, 2, H, W)`` → ``(B, H, W)`` (``(2, H, W)`` → ``(H, W)``).
    Values ≤ 0 mark folding (the map is not invertible there).
    """
    if isinstance(flow, np.ndarray):
        _check_numpy_flow(flow, "flow")
        return jacobian_determinant(flow_to_torch(flow)).numpy()
    _check_torch_flow(flow, "flow")
    f = flow if flow.ndim == 4 else flow[None]
    dy = torch.gradient(f, dim=2)[0]  # d/d(row)
    dx = torch.gradient(f, dim=3)[0]  # d/d(column)
    det = (1.0 + dx[:, 0]) * (1.0 + dy[:, 1]) - dy[:, 0] * dx[:, 1]
    return det if flow.ndim == 4 else det[0]


def source_inside(flow, *, margin: float = 0.0):
    """Pixels whose source ``x + flow(x)`` lies inside the image: bool ``(H, W)`` for numpy ``(H, W, 2)``,
    ``(B, H, W)`` for torch ``(B, 2, H, W)`` (``(H, W)`` for ``(2, H, W)``).

    Inside means within ``[−margin, W − 1 + margin] × [−margin, H − 1 + margin]``: ``margin=0`` keeps the
    pixel centres (where ``warp`` interpolates without border padding), ``0.5`` the pixels' whole area.
    Tissue that entered the field of view has its source outside the reference image.
    """
    if isinstance(flow, np.ndarray):
        _check_numpy_flow(flow, "flow")
        return source_inside(flow_to_torch(flow), margin=margin).numpy()
    _check_torch_flow(flow, "flow")
    h, w = flow.shape[-2:]
    src = identity_grid(h, w, device=flow.device, dtype=flow.dtype) + flow
    x, y = src[..., 0, :, :], src[..., 1, :, :]
    return (x >= -margin) & (x <= w - 1 + margin) & (y >= -margin) & (y <= h - 1 + margin)


def flow_to_color(*flows) -> np.ndarray | tuple[np.ndarray, ...]:
    """Colour images ``(H, W, 3)`` uint8 of flows (torchvision's ``flow_to_image`` colour wheel).

    Several flows (numpy ``(H, W, 2)`` or torch ``(2, H, W)``) share one normalisation, so their
    colours compare; one flow gives one image, several a tuple. Undefined (NaN) ground truth is drawn black.
    """
    from torchvision.utils import flow_to_image

    tensors = [flow_to_torch(f) if isinstance(f, np.ndarray) else f.detach().float().cpu() for f in flows]
    widths = [t.shape[-1] for t in tensors]
    joint_flow = torch.cat(tensors, dim=-1)
    undefined = joint_flow.isnan().any(dim=0).numpy()
    joint = flow_to_image(torch.nan_to_num(joint_flow)).permute(1, 2, 0).numpy()
    joint[undefined] = 0
    images = tuple(np.split(joint, np.cumsum(widths)[:-1], axis=1))
    return images[0] if len(images) == 1 else images


def _check_numpy_flow(flow: np.ndarray, name: str, allow_batch: bool = False) -> None:
    ok = flow.ndim == 3 or (allow_batch and flow.ndim == 4)
    if not isinstance(flow, np.ndarray) or not ok or flow.shape[-1] != 2:
        expected = "(H, W, 2)" + (" or (B, H, W, 2)" if allow_batch else "")
        raise ValueError(f"{name}: expected a numpy flow of shape {expected}, got {getattr(flow, 'shape', type(flow))}")


def _check_torch_flow(flow: torch.Tensor, name: str) -> None:
    if flow.ndim not in (3, 4) or flow.shape[-3] != 2:
        raise ValueError(f"{name}: expected a torch flow of shape (2, H, W) or (B, 2, H, W), got {tuple(flow.shape)}")
