"""Private stand-in for ``humanoid_vs_ros.homography.normalize_homography`` (until on main)."""

import numpy as np

try:  # pragma: no cover - depends on the lead's merge
    from humanoid_vs_ros.homography import normalize_homography  # noqa: F401
except ImportError:  # pragma: no cover
    def normalize_homography(G_px: np.ndarray, K: np.ndarray) -> np.ndarray:
        """Return H = K^-1 G K scaled so that its middle singular value is 1, shape (3, 3).

        ``G_px`` maps target pixels to current pixels (core API convention); the sign is chosen
        so that det(H) > 0.
        """
        H = np.linalg.solve(K, G_px @ K)
        s = np.linalg.svd(H, compute_uv=False)
        H = H / s[1]
        if np.linalg.det(H) < 0:
            H = -H
        return H
