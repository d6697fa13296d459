"""The glTF 2.0 / GLB container, read: pygltflib parses it; this module decodes its buffers,
accessors and images into NumPy arrays, failing with a GltfError that names the file."""

from __future__ import annotations

import base64
import io
import logging
from pathlib import Path

import numpy as np
import pygltflib
from PIL import Image

from srssis import SrssisError

log = logging.getLogger(__name__)

SUPPORTED_EXTENSIONS = {"KHR_lights_punctual", "KHR_materials_emissive_strength"}
# Extensions whose absence only changes appearance: ignoring them is a warning, not an error.
IGNORABLE_EXTENSIONS = {
    "KHR_texture_transform", "KHR_materials_specular", "KHR_materials_ior", "KHR_materials_clearcoat",
    "KHR_materials_sheen", "KHR_materials_transmission", "KHR_materials_volume", "KHR_materials_unlit",
    "KHR_materials_variants", "KHR_mesh_quantization", "KHR_materials_iridescence", "KHR_materials_anisotropy",
    "KHR_materials_dispersion", "KHR_texture_webp", "EXT_texture_webp",
}

_COMPONENT_DTYPES = {5120: np.int8, 5121: np.uint8, 5122: np.int16, 5123: np.uint16, 5125: np.uint32, 5126: np.float32}
_TYPE_SIZES = {"SCALAR": 1, "VEC2": 2, "VEC3": 3, "VEC4": 4, "MAT2": 4, "MAT3": 9, "MAT4": 16}
MAX_ACCESSOR_COUNT = 1 << 27  # a zero-filled accessor has no data to bound its size


class GltfError(SrssisError):
    pass


class GltfReader:
    """A parsed glTF 2.0 / GLB file and the arrays in it, decoded on demand and kept; every fault a
    GltfError naming the file, every warning logged once and kept in `warnings`."""

    def __init__(self, path: Path):
        self.path = path
        self.warnings: list[str] = []
        try:
            self.gltf = pygltflib.GLTF2().load(str(path))
        except Exception as exc:  # pygltflib raises whatever its parser hit
            raise GltfError(f"{path}: not a valid glTF 2.0 / GLB file ({type(exc).__name__}: {exc})") from None
        if self.gltf is None:
            raise GltfError(f"{path}: not a valid glTF 2.0 / GLB file")
        version = (self.gltf.asset.version if self.gltf.asset else None) or ""
        if not version.startswith("2."):
            raise GltfError(f"{path}: glTF asset version {version!r} is not 2.x")
        self._buffers: dict[int, bytes] = {}
        self._images: dict[int, np.ndarray] = {}

    def fail(self, message: str):
        raise GltfError(f"{self.path}: {message}")

    def warn(self, message: str):
        if message not in self.warnings:
            self.warnings.append(message)
            log.warning("%s: %s", self.path.name, message)

    # --- extensions -----------------------------------------------------------------------------
    def check_extensions(self):
        for ext in self.gltf.extensionsRequired or []:
            if ext not in SUPPORTED_EXTENSIONS:
                self.fail(f"requires extension {ext}, which this loader does not support")
        for ext in self.gltf.extensionsUsed or []:
            if ext not in SUPPORTED_EXTENSIONS:
                self.warn(f"ignoring unsupported optional extension {ext}")

    # --- binary data ----------------------------------------------------------------------------
    def buffer(self, index: int) -> bytes:
        if index not in self._buffers:
            if not 0 <= index < len(self.gltf.buffers):
                self.fail(f"buffer {index} does not exist")
            buf = self.gltf.buffers[index]
            self._buffers[index] = self._uri_bytes(buf.uri) if buf.uri else (self.gltf.binary_blob() or b"")
            if len(self._buffers[index]) < buf.byteLength:
                self.fail(f"buffer {index} holds {len(self._buffers[index])} bytes, fewer than its byteLength {buf.byteLength}")
        return self._buffers[index]

    def _uri_bytes(self, uri: str) -> bytes:
        if uri.startswith("data:"):
            try:
                return base64.b64decode(uri.split(",", 1)[1])
            except Exception:
                self.fail("a data: URI is not valid base64")
        target = (self.path.parent / uri).resolve()
        if not target.is_file():
            self.fail(f"external resource {uri!r} not found beside the file")
        return target.read_bytes()

    def buffer_view(self, index: int) -> tuple[bytes, int, int | None]:
        if index is None or not 0 <= index < len(self.gltf.bufferViews):
            self.fail(f"bufferView {index} does not exist")
        view = self.gltf.bufferViews[index]
        data = self.buffer(view.buffer)
        start, length = view.byteOffset or 0, view.byteLength
        if start + length > len(data):
            self.fail(f"bufferView {index} runs past the end of its buffer")
        return data[start : start + length], length, view.byteStride

    def accessor(self, index: int) -> np.ndarray:
        if index is None or not 0 <= index < len(self.gltf.accessors):
            self.fail(f"accessor {index} does not exist")
        acc = self.gltf.accessors[index]
        if acc.componentType not in _COMPONENT_DTYPES or acc.type not in _TYPE_SIZES:
            self.fail(f"accessor {index} has an invalid componentType/type ({acc.componentType}, {acc.type})")
        dtype = np.dtype(_COMPONENT_DTYPES[acc.componentType]).newbyteorder("<")
        width = _TYPE_SIZES[acc.type]
        if not 0 <= (acc.count or 0) <= MAX_ACCESSOR_COUNT:
            self.fail(f"accessor {index} has an implausible count {acc.count}")
        if acc.bufferView is None:
            out = np.zeros((acc.count, width), dtype)
        else:
            data, length, stride = self.buffer_view(acc.bufferView)
            elem = dtype.itemsize * width
            stride = stride or elem
            offset = acc.byteOffset or 0
            if acc.count and offset + stride * (acc.count - 1) + elem > length:
                self.fail(f"accessor {index} reads past the end of bufferView {acc.bufferView}")
            raw = np.frombuffer(data, np.uint8, count=stride * (acc.count - 1) + elem if acc.count else 0, offset=offset)
            rows = np.lib.stride_tricks.as_strided(raw, shape=(acc.count, elem), strides=(stride, 1))
            out = np.ascontiguousarray(rows).view(dtype).reshape(acc.count, width).copy()
        if acc.sparse is not None:
            out = self._apply_sparse(acc, out, dtype, width)
        if acc.normalized and dtype.kind in "iu":
            out = np.maximum(out.astype(np.float32) / np.iinfo(dtype).max, -1.0)
        return out

    def _apply_sparse(self, acc, out, dtype, width):
        sp = acc.sparse
        idx_dtype = np.dtype(_COMPONENT_DTYPES[sp.indices.componentType]).newbyteorder("<")
        idx_data, _, _ = self.buffer_view(sp.indices.bufferView)
        idx = np.frombuffer(idx_data, idx_dtype, count=sp.count, offset=sp.indices.byteOffset or 0)
        val_data, _, _ = self.buffer_view(sp.values.bufferView)
        vals = np.frombuffer(val_data, dtype, count=sp.count * width, offset=sp.values.byteOffset or 0)
        if idx.size and idx.max() >= len(out):
            self.fail("a sparse accessor indexes past its count")
        out = out.copy()
        out[idx] = vals.reshape(sp.count, width)
        return out

    def image(self, index: int) -> np.ndarray:
        """sRGB-encoded uint8 RGB (H, W, 3)."""
        if index not in self._images:
            if not 0 <= index < len(self.gltf.images):
                self.fail(f"image {index} does not exist")
            img = self.gltf.images[index]
            raw = self.buffer_view(img.bufferView)[0] if img.bufferView is not None else self._uri_bytes(img.uri or "")
            try:
                pil = Image.open(io.BytesIO(raw))
                if pil.mode in ("RGBA", "LA") or "transparency" in pil.info:
                    self.warn("texture alpha is ignored (all surfaces are opaque)")
                self._images[index] = np.asarray(pil.convert("RGB"))
            except Exception as exc:
                self.fail(f"image {index} cannot be decoded ({exc})")
        return self._images[index]
