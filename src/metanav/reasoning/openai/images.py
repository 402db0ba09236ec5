"""Images for VLM prompts: numpy RGB → downsampled PNG/JPEG → base64 data URL.

The paper sends VLM images at 360×360; the size is ``ReasoningConfig.image_size``. Encoding is
deterministic (same array → same bytes), so requests with images hit the response cache on a rerun.
"""

from __future__ import annotations

import base64
import hashlib
import io
import threading
from collections import OrderedDict

import numpy as np
from PIL import Image

FORMATS = {"jpeg": "JPEG", "jpg": "JPEG", "png": "PNG"}


def to_uint8_rgb(image: np.ndarray) -> np.ndarray:
    """(H, W, 3|4) or (H, W) uint8, or float in [0, 1] → (H, W, 3) uint8; anything else is an error."""
    arr = np.asarray(image)
    if arr.ndim == 2:
        arr = np.repeat(arr[:, :, None], 3, axis=2)
    if arr.ndim != 3 or arr.shape[2] not in (3, 4) or arr.shape[0] == 0 or arr.shape[1] == 0:
        raise ValueError(f"an image must be (H, W, 3) RGB, got shape {arr.shape}")
    arr = arr[:, :, :3]
    if arr.dtype == np.uint8:
        return np.ascontiguousarray(arr)
    if np.issubdtype(arr.dtype, np.floating):
        if not np.isfinite(arr).all():
            raise ValueError("image contains non-finite values")
        scale = 255.0 if float(arr.max(initial=0.0)) <= 1.0 else 1.0
        return np.clip(arr * scale, 0, 255).round().astype(np.uint8)
    if np.issubdtype(arr.dtype, np.integer):
        return np.clip(arr, 0, 255).astype(np.uint8)
    raise ValueError(f"unsupported image dtype {arr.dtype}")


_ENCODED: OrderedDict[tuple, str] = OrderedDict()
_ENCODED_MAX = 256  # frontier views recur across replanning cycles; a cache hit must not re-encode
_ENCODED_LOCK = threading.Lock()


def encode_image(image: np.ndarray, size: int, fmt: str = "jpeg", quality: int = 90) -> str:
    """A ``data:image/...;base64,`` URL of the image resized to ``size``×``size`` (area filter).

    Memoized by a digest of the pixels: the same view is encoded once per process."""
    arr = to_uint8_rgb(image)
    key = (hashlib.sha1(arr.tobytes()).hexdigest(), arr.shape, int(size), fmt.lower(), int(quality))
    with _ENCODED_LOCK:
        hit = _ENCODED.get(key)
        if hit is not None:
            _ENCODED.move_to_end(key)
            return hit
    url = _encode(arr, size, fmt, quality)
    with _ENCODED_LOCK:
        _ENCODED[key] = url
        while len(_ENCODED) > _ENCODED_MAX:
            _ENCODED.popitem(last=False)
    return url


def _encode(image: np.ndarray, size: int, fmt: str, quality: int) -> str:
    if int(size) <= 0:
        raise ValueError(f"image size must be positive, got {size}")
    key = fmt.lower()
    if key not in FORMATS:
        raise ValueError(f"image format must be one of {sorted(FORMATS)}, got {fmt!r}")
    pil = Image.fromarray(to_uint8_rgb(image), mode="RGB")
    if pil.size != (size, size):
        pil = pil.resize((int(size), int(size)), Image.Resampling.BOX if pil.width >= size else Image.Resampling.BICUBIC)
    buf = io.BytesIO()
    if FORMATS[key] == "JPEG":
        pil.save(buf, format="JPEG", quality=int(quality), optimize=False)
        mime = "image/jpeg"
    else:
        pil.save(buf, format="PNG", optimize=False)
        mime = "image/png"
    return f"data:{mime};base64,{base64.b64encode(buf.getvalue()).decode('ascii')}"


def decode_data_url(url: str) -> np.ndarray:
    """Inverse of :func:`encode_image` (used by tests and the fake server): data URL → RGB array."""
    if not url.startswith("data:image/") or ";base64," not in url:
        raise ValueError("not a base64 image data URL")
    raw = base64.b64decode(url.split(",", 1)[1])
    return np.asarray(Image.open(io.BytesIO(raw)).convert("RGB"))
