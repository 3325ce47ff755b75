"""SIFT feature maps (thesis Section 4.2.2): binary masks of disks around OpenCV SIFT keypoints.

Used by the feature-aware cyclic loss (Eq 4.4) and the F-SSIM metric. Computed in the data pipeline
(dataset items), never in the training step.
"""

from __future__ import annotations

import cv2
import numpy as np


def sift_feature_map(image: np.ndarray, *, radius: int = 8, max_features: int = 0, contrast_threshold: float = 0.04) -> np.ndarray:
    """``(H, W)`` image (uint8, or float in [0, 1]) → ``(H, W)`` float32 map, 1 within ``radius`` px of a keypoint.

    ``max_features`` = 0 keeps every keypoint OpenCV finds. An image without keypoints gives all zeros.
    """
    if image.ndim != 2:
        raise ValueError(f"sift_feature_map: expected a 2-D grayscale image, got shape {image.shape}")
    if radius < 1:
        raise ValueError(f"radius: expected >= 1 px, got {radius}")
    u8 = image if image.dtype == np.uint8 else np.clip(np.rint(image * 255.0), 0, 255).astype(np.uint8)
    keypoints = cv2.SIFT_create(nfeatures=max_features, contrastThreshold=contrast_threshold).detect(u8, None)
    mask = np.zeros(u8.shape, np.uint8)
    for kp in keypoints:
        cv2.circle(mask, (int(round(kp.pt[0])), int(round(kp.pt[1]))), radius, 1, thickness=-1)
    return mask.astype(np.float32)
