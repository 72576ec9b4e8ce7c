"""EXT_meshopt_compression and KHR_meshopt_compression: a compressed bufferView back as bytes.

A compressed bufferView names, in its extension, where the compressed bytes are (`buffer`,
`byteOffset`, `byteLength`), what they decode to (`count` elements of `byteStride` bytes), how they
were coded (`mode`: ATTRIBUTES, TRIANGLES or INDICES) and the filter that undoes a quantisation
(`filter`: OCTAHEDRAL normals, QUATERNION rotations, EXPONENTIAL floats, COLOR as YCoCg; KHR only
adds COLOR and version 1 of the attribute codec). Decoding is meshoptimizer's own, through the
`meshopt` package (a wheel that vendors meshoptimizer 1.3, the JavaScript decoder's API); it is
imported only when a file has such a view.
"""

from __future__ import annotations

import numpy as np

from viewer.scene.gltf_checks import Broken


def decode_view(data: bytes, ext: dict, pointer: str) -> bytes:
    """The `count * byteStride` bytes that `data` (the compressed bytes) stands for."""
    try:
        import meshopt
    except ImportError:  # pragma: no cover - a dependency; only a broken install lacks it
        raise Broken(pointer, "is meshopt-compressed and the meshopt package is not installed") from None
    count, stride, mode = ext["count"], ext["byteStride"], ext["mode"]
    filter_ = ext.get("filter", "NONE")
    try:
        out = meshopt.decode_gltf_buffer(bytes(data), count, stride, mode, filter_)
    except (ValueError, RuntimeError, MemoryError) as exc:
        raise Broken(pointer, f"its meshopt data does not decode ({mode}, {filter_}: {exc or exc.__class__.__name__})") from None
    out = np.ascontiguousarray(out)
    if mode != "ATTRIBUTES":  # indices come back as uint32 whatever their stored size
        out = out.astype(np.uint16 if stride == 2 else np.uint32)
    raw = out.view(np.uint8).reshape(-1)
    if raw.size != count * stride:
        raise Broken(pointer, f"its meshopt data decoded to {raw.size} bytes, not {count} x {stride}")
    return raw.tobytes()
