"""Writers of small recordings in every supported format, for the reader tests and benchmarks.

Each writer is written from the format's description (not from the reader), so a test that
writes with it and reads with :mod:`tracking.io` checks the two against each other. The
``.cihx`` mimics the real Photron file in ../shared/realdata/pymraw-ball-30kfps: a binary
preamble, then ``<cih>`` XML with the same element paths.
"""

from __future__ import annotations

import json
import struct
from collections.abc import Iterable
from pathlib import Path
from typing import Any

import cv2
import numpy as np
import tifffile


def make_frames(n: int = 12, shape: tuple[int, int] = (48, 64), bits: int = 8, seed: int = 0) -> np.ndarray:
    """Frames that differ from each other everywhere: a moving dark disk on a noisy gradient.

    Values use the full ``bits`` range; consecutive frames differ by far more than JPEG error.
    """
    rng = np.random.default_rng(seed)
    rows, cols = np.mgrid[0 : shape[0], 0 : shape[1]]
    top = 2**bits - 1
    frames = np.empty((n, *shape), dtype=np.uint8 if bits <= 8 else np.uint16)
    for i in range(n):
        centre_row = shape[0] * (0.2 + 0.6 * i / max(n - 1, 1))
        disk = (rows - centre_row) ** 2 + (cols - shape[1] / 2) ** 2 < (shape[0] / 5) ** 2
        background = 0.55 + 0.35 * cols / shape[1]
        image = np.where(disk, 0.1, background) + rng.normal(0, 0.01, shape)
        frames[i] = np.clip(np.rint(image * top), 0, top)
    return frames


def pack_12bit(frames: np.ndarray) -> bytes:
    """Big-endian 12-bit packing: pixels p0, p1 -> bytes p0>>4, (p0&15)<<4 | p1>>8, p1&255."""
    flat = frames.astype(np.uint16).reshape(-1, 2)
    p0, p1 = flat[:, 0], flat[:, 1]
    packed = np.empty((len(flat), 3), dtype=np.uint8)
    packed[:, 0] = p0 >> 4
    packed[:, 1] = ((p0 & 0x0F) << 4) | (p1 >> 8)
    packed[:, 2] = p1 & 0xFF
    return packed.tobytes()


def unpack_12bit_reference(packed: np.ndarray) -> np.ndarray:
    """12-bit big-endian unpacking written differently from the reader: via a bit array."""
    bits = np.unpackbits(np.asarray(packed, dtype=np.uint8)).reshape(-1, 12).astype(np.uint16)
    return (bits * 2 ** np.arange(11, -1, -1, dtype=np.uint16)).sum(axis=1).astype(np.uint16)


def cihx_text(n: int, shape: tuple[int, int], storage_bits: int, effective_bits: int,
              record_rate: float | str = 4000, skip: int = 1, shutter_ns: int = 20000,
              side: str = "Lower") -> bytes:
    """A ``.cihx`` header laid out like the real FASTCAM one (preamble + XML)."""
    rows, cols = shape
    xml = f"""<cih>
    <fileInfo><version>1.0</version><date>2026/12/13</date></fileInfo>
    <imageFileInfo><fileFormat>Mraw</fileFormat>
        <resolution><width>{cols}</width><height>{rows}</height></resolution></imageFileInfo>
    <imageDataInfo>
        <resolution><width>{cols}</width><height>{rows}</height></resolution>
        <colorInfo><type>Raw</type><bit>{storage_bits}</bit></colorInfo>
        <effectiveBit><depth>{effective_bits}</depth><side>{side}</side></effectiveBit>
    </imageDataInfo>
    <frameInfo><recordedFrame>{n}</recordedFrame><totalFrame>{n}</totalFrame>
        <startFrame>0</startFrame><skipFrame>{skip}</skipFrame></frameInfo>
    <recordInfo><recordRate>{record_rate}</recordRate><shutterSpeed>50000</shutterSpeed>
        <shutterSpeedNsec>{shutter_ns}</shutterSpeedNsec></recordInfo>
    <deviceInfo><deviceName>test camera</deviceName></deviceInfo>
</cih>
"""
    preamble = b"!!! This file can not be edited. !!!" + bytes(92) + b"\x80\xf6\xb5\x6f"
    return preamble + xml.encode() + bytes(64)


def write_mraw(stem: Path, frames: Iterable[np.ndarray], n: int, shape: tuple[int, int],
               storage_bits: int, effective_bits: int | None = None, header: str = "cihx",
               record_rate: float = 4000, skip: int = 1, side: str = "Lower") -> Path:
    """``<stem>.mraw`` + ``<stem>.cihx`` (or ``.cih``) from an iterable of frames (streamed)."""
    effective_bits = effective_bits or storage_bits
    mraw = stem.with_suffix(".mraw")
    with mraw.open("wb") as out:
        for frame in frames:
            if storage_bits == 12:
                out.write(pack_12bit(frame))
            else:
                out.write(frame.astype("<u2" if storage_bits == 16 else "u1").tobytes())
    if header == "cihx":
        stem.with_suffix(".cihx").write_bytes(
            cihx_text(n, shape, storage_bits, effective_bits, record_rate, skip, side=side)
        )
    else:
        lines = [
            "#Camera Information Header", "Camera Type : test camera",
            f"Record Rate(fps) : {record_rate:g}", "Shutter Speed(s) : 1/50000",
            f"Total Frame : {n}", "Start Frame : 0", f"Save Step : {skip}",
            f"Image Width : {shape[1]}", f"Image Height : {shape[0]}", "Color Type : Mono",
            f"Color Bit : {storage_bits}", "File Format : MRaw",
            f"EffectiveBit Depth : {effective_bits}", f"EffectiveBit Side : {side}", "", "END",
        ]
        stem.with_suffix(".cih").write_text("\n".join(lines) + "\n")
    return mraw


def write_cine(path: Path, frames: np.ndarray, header_fps: int, stamps_s: np.ndarray,
               real_bpp: int = 12, shutter_ns: int = 10000, setup_length: int = 7240) -> Path:
    """An uncompressed monochrome Phantom CINE: rows stored bottom-up, 8-byte annotations.

    ``setup_length`` < 1572 writes an old-style SETUP holding only the 16-bit frame rate.
    """
    n, rows, cols = frames.shape
    bit_count = 8 * frames.dtype.itemsize
    setup = bytearray(setup_length)
    struct.pack_into("<H", setup, 0, min(header_fps, 65535))
    struct.pack_into("<H", setup, 142, setup_length)
    if setup_length >= 1572:
        struct.pack_into("<I", setup, 768, header_fps)
        struct.pack_into("<I", setup, 896, real_bpp)
        struct.pack_into("<I", setup, 1568, shutter_ns)
    fixed = np.round(np.asarray(stamps_s) * 2**32).astype(np.uint64) + (1_700_000_000 << 32)
    tag = struct.pack("<IHH", 8 + 8 * n, 1002, 0) + fixed.astype("<u8").tobytes()
    off_bitmap, off_setup = 44, 84
    off_offsets = off_setup + setup_length + len(tag)
    first_image = off_offsets + 8 * n
    image_bytes = rows * cols * frames.dtype.itemsize
    offsets = first_image + np.arange(n, dtype=np.int64) * (8 + image_bytes)
    header = struct.pack("<2sHHHiIiIIIIQ", b"CI", 44, 0, 1, 0, n, -3, n,
                         off_bitmap, off_setup, off_offsets, 0)
    bitmap = struct.pack("<IiiHHIIiiII", 40, cols, rows, 1, bit_count, 0, image_bytes, 0, 0, 0, 0)
    with path.open("wb") as out:
        out.write(header + bitmap + bytes(setup) + tag + offsets.astype("<i8").tobytes())
        for frame in frames:
            out.write(struct.pack("<II", 8, image_bytes))
            out.write(np.ascontiguousarray(frame[::-1]).astype(frames.dtype.newbyteorder("<")).tobytes())
    return path


def write_video(path: Path, frames: np.ndarray, fourcc: str | int, fps: float = 30.0) -> Path:
    """AVI/MKV through OpenCV: "MJPG" (lossy 8-bit), 0 (raw 8-bit), "FFV1" (exact 8/16-bit)."""
    code = fourcc if isinstance(fourcc, int) else cv2.VideoWriter_fourcc(*fourcc)
    size = (frames.shape[2], frames.shape[1])
    params = [cv2.VIDEOWRITER_PROP_IS_COLOR, 0]
    if frames.dtype == np.uint16:
        params += [cv2.VIDEOWRITER_PROP_DEPTH, cv2.CV_16U]
    writer = cv2.VideoWriter(str(path), cv2.CAP_FFMPEG, code, fps, size, params)
    assert writer.isOpened(), f"cannot write {path}"
    for frame in frames:
        writer.write(frame)
    writer.release()
    return path


def write_tiff(path: Path, frames: np.ndarray, **kwargs: Any) -> Path:
    """A multi-page TIFF via tifffile (``compression=``, ``metadata=`` passed through)."""
    kwargs.setdefault("photometric", "minisblack")  # else 3 frames become one RGB image
    tifffile.imwrite(path, frames, **kwargs)
    return path


def write_image_folder(folder: Path, frames: np.ndarray, suffix: str = ".png") -> Path:
    """One numbered image per frame, numbers unpadded so name order != frame order."""
    folder.mkdir(parents=True, exist_ok=True)
    for i, frame in enumerate(frames):
        target = folder / f"img_{i}{suffix}"
        if suffix == ".png":
            assert cv2.imwrite(str(target), frame)
        else:
            tifffile.imwrite(target, frame)
    return folder


def write_json(path: Path, data: Any) -> Path:
    """A JSON sidecar / experiment.json."""
    path.write_text(json.dumps(data))
    return path


class CountingCapture:
    """A cv2.VideoCapture that counts the frames it decodes (``read`` and ``grab``): wrap
    what ``tracking.io._opencv._capture`` returns with it."""

    def __init__(self, capture) -> None:
        self._capture = capture
        self.decoded = 0

    def read(self, *args):
        self.decoded += 1
        return self._capture.read(*args)

    def grab(self):
        self.decoded += 1
        return self._capture.grab()

    def __getattr__(self, name: str):
        return getattr(self._capture, name)
