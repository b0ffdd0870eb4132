"""Photron MRAW recordings with their ``.cihx`` (XML) or ``.cih`` (text) header.

The ``.mraw`` file is headerless: frames follow each other, 8-bit, 16-bit little-endian, or
12-bit packed big-endian (3 bytes hold 2 pixels). 12-bit frames are unpacked one at a time,
so memory never holds more than the frames asked for.

Header fields used (``.cihx`` XML path / ``.cih`` key):

==============  ===================================  ==========================
field           .cihx                                .cih
==============  ===================================  ==========================
width, height   imageDataInfo/resolution/width       Image Width / Image Height
frames          frameInfo/totalFrame                 Total Frame
storage bits    imageDataInfo/colorInfo/bit          Color Bit
effective bits  imageDataInfo/effectiveBit/depth     EffectiveBit Depth
bit side        imageDataInfo/effectiveBit/side      EffectiveBit Side
record rate     recordInfo/recordRate (Hz)           Record Rate(fps)
saved every     frameInfo/skipFrame                  Save Step
exposure        recordInfo/shutterSpeedNsec (ns)     Shutter Speed(s) ("1/N" s)
start frame     frameInfo/startFrame                 Start Frame
camera          deviceInfo/deviceName                Camera Type
==============  ===================================  ==========================

The fps of the saved frames is record rate / saved-every (PFV's "Save Step").
"""

from __future__ import annotations

import xml.etree.ElementTree as ElementTree
from dataclasses import dataclass
from fractions import Fraction
from pathlib import Path

import numpy as np

from tracking.errors import RecordingError
from tracking.io._rawfile import RawFile, unpack_12bit
from tracking.io.base import FrameSource

HEADER_SUFFIXES = (".cihx", ".cih")


@dataclass(frozen=True)
class CihHeader:
    """The fields of a Photron header this reader needs (see the module docstring)."""

    width: int
    height: int
    n_frames: int
    storage_bits: int
    effective_bits: int
    effective_side: str
    record_rate_hz: float
    save_step: int
    exposure_s: float | None
    start_frame: int | None
    camera: str


def find_header(mraw: Path) -> Path:
    """The ``.cihx`` or ``.cih`` beside an ``.mraw`` (same stem), ``.cihx`` first."""
    for suffix in HEADER_SUFFIXES:
        candidate = mraw.with_suffix(suffix)
        if candidate.is_file():
            return candidate
    raise RecordingError(
        mraw, "no Photron header beside it: expected " + " or ".join(
            mraw.with_suffix(s).name for s in HEADER_SUFFIXES
        )
    )


def read_cih(path: Path) -> CihHeader:
    """Parse a ``.cihx`` or ``.cih`` header.

    Raises
    ------
    RecordingError
        Missing, unreadable or non-numeric fields, naming the header file.
    """
    try:
        raw = path.read_bytes()
    except OSError as exc:
        raise RecordingError(path, f"cannot read Photron header: {exc.strerror}") from exc
    fields = _cihx_fields(path, raw) if path.suffix.lower() == ".cihx" else _cih_fields(raw)

    def number(name: str, kind: type = int, required: bool = True) -> float | int | None:
        text = fields.get(name)
        if text is None or text.strip() == "":
            if required:
                raise RecordingError(path, f"Photron header lacks the field {name!r}")
            return None
        try:
            return kind(text.strip())
        except ValueError as exc:
            raise RecordingError(path, f"field {name!r} is not a number: {text!r}") from exc

    exposure_s: float | None = None
    if fields.get("shutter_ns"):
        exposure_s = float(number("shutter_ns", float)) * 1e-9
    elif fields.get("shutter_s"):
        try:
            exposure_s = float(Fraction(fields["shutter_s"].strip()))
        except (ValueError, ZeroDivisionError) as exc:
            raise RecordingError(
                path, f"field 'Shutter Speed(s)' is not a time: {fields['shutter_s']!r}"
            ) from exc
    storage_bits = int(number("storage_bits"))
    header = CihHeader(
        width=int(number("width")),
        height=int(number("height")),
        n_frames=int(number("n_frames")),
        storage_bits=storage_bits,
        effective_bits=int(number("effective_bits", required=False) or storage_bits),
        effective_side=(fields.get("effective_side") or "Lower").strip().lower(),
        record_rate_hz=float(number("record_rate", float)),
        save_step=int(number("save_step", required=False) or 1),
        exposure_s=exposure_s,
        start_frame=number("start_frame", required=False),  # type: ignore[arg-type]
        camera=(fields.get("camera") or "").strip(),
    )
    _check_header(path, header)
    return header


def _check_header(path: Path, header: CihHeader) -> None:
    if header.width <= 0 or header.height <= 0 or header.n_frames <= 0:
        raise RecordingError(
            path,
            f"header gives {header.n_frames} frames of {header.width}x{header.height} px; "
            "all must be positive",
        )
    if header.storage_bits not in (8, 12, 16):
        raise RecordingError(
            path, f"{header.storage_bits}-bit MRAW is not supported (only 8, 12 and 16 bit)"
        )
    if not 1 <= header.effective_bits <= header.storage_bits:
        raise RecordingError(
            path, f"effective bit depth {header.effective_bits} exceeds {header.storage_bits}"
        )
    if header.storage_bits == 12 and (header.width * header.height) % 2:
        raise RecordingError(path, "12-bit packed frames need an even number of pixels")
    if header.record_rate_hz <= 0 or header.save_step <= 0:
        raise RecordingError(
            path,
            f"record rate {header.record_rate_hz:g} fps / save step {header.save_step} "
            "must be positive",
        )


_CIHX_PATHS = {
    "width": "imageDataInfo/resolution/width",
    "height": "imageDataInfo/resolution/height",
    "n_frames": "frameInfo/totalFrame",
    "storage_bits": "imageDataInfo/colorInfo/bit",
    "effective_bits": "imageDataInfo/effectiveBit/depth",
    "effective_side": "imageDataInfo/effectiveBit/side",
    "record_rate": "recordInfo/recordRate",
    "save_step": "frameInfo/skipFrame",
    "shutter_ns": "recordInfo/shutterSpeedNsec",
    "start_frame": "frameInfo/startFrame",
    "camera": "deviceInfo/deviceName",
}

_CIH_KEYS = {
    "Image Width": "width",
    "Image Height": "height",
    "Total Frame": "n_frames",
    "Color Bit": "storage_bits",
    "EffectiveBit Depth": "effective_bits",
    "EffectiveBit Side": "effective_side",
    "Record Rate(fps)": "record_rate",
    "Save Step": "save_step",
    "Shutter Type2(nsec)": "shutter_ns",
    "Shutter Speed(s)": "shutter_s",
    "Start Frame": "start_frame",
    "Camera Type": "camera",
}


def _cihx_fields(path: Path, raw: bytes) -> dict[str, str]:
    """The XML between ``<cih>`` and ``</cih>`` (the file starts with a binary preamble)."""
    start, end = raw.find(b"<cih>"), raw.rfind(b"</cih>")
    if start < 0 or end < start:
        raise RecordingError(path, "not a .cihx header: no <cih>...</cih> XML block found")
    try:
        root = ElementTree.fromstring(raw[start : end + len(b"</cih>")].decode("utf-8", "ignore"))
    except ElementTree.ParseError as exc:
        raise RecordingError(path, f"invalid XML in .cihx header: {exc}") from exc
    fields = {}
    for name, xpath in _CIHX_PATHS.items():
        node = root.find(xpath)
        if node is not None and node.text is not None:
            fields[name] = node.text
    return fields


def _cih_fields(raw: bytes) -> dict[str, str]:
    """``Key : value`` lines of a text ``.cih``, up to the first blank line."""
    fields: dict[str, str] = {}
    for line in raw.decode("latin-1").splitlines():
        if not line.strip():
            if fields:
                break
            continue
        key, sep, value = line.partition(" : ")
        if sep and key.strip() in _CIH_KEYS:
            fields.setdefault(_CIH_KEYS[key.strip()], value)
    return fields


class MrawSource(FrameSource):
    """Frames of a Photron ``.mraw`` file (see the module docstring).

    Parameters
    ----------
    path : Path
        The ``.mraw`` file, or its ``.cihx``/``.cih`` header.
    """

    def __init__(self, path: Path) -> None:
        if path.suffix.lower() in HEADER_SUFFIXES:
            header_path, path = path, path.with_suffix(".mraw")
            if not path.is_file():
                raise RecordingError(header_path, f"no frame file {path.name} beside the header")
        else:
            header_path = find_header(path)
        cih = read_cih(header_path)
        self.path = path
        self.header_path = header_path
        self._cih = cih
        self._n_frames = cih.n_frames
        self._shape = (cih.height, cih.width)
        pixels = cih.width * cih.height
        self._frame_bytes = pixels * cih.storage_bits // 8
        self._dtype = np.dtype(np.uint8 if cih.storage_bits == 8 else np.uint16)
        if cih.storage_bits == 12:
            self._bit_depth = 12
        elif cih.effective_side == "lower":
            self._bit_depth = min(cih.effective_bits, cih.storage_bits)
        else:  # effective bits in the high end: values span the full storage width
            self._bit_depth = cih.storage_bits
        self._file = RawFile(path)
        expected = self._n_frames * self._frame_bytes
        if self._file.size < expected:
            whole = self._file.size // self._frame_bytes
            self._file.close()
            raise RecordingError(
                path,
                f"file is truncated: {header_path.name} promises {self._n_frames} frames "
                f"({expected} bytes) but the file holds {self._file.size} bytes "
                f"({whole} whole frames)",
            )
        self._header = {
            "fps": cih.record_rate_hz / cih.save_step,
            "camera": cih.camera,
        }
        if cih.exposure_s is not None:
            self._header["exposure_s"] = cih.exposure_s
        if cih.start_frame is not None:
            self._header["start_frame"] = cih.start_frame
        if cih.save_step != 1:
            self._header["save_step"] = cih.save_step

    def _read_frame(self, index: int) -> np.ndarray:
        offset = index * self._frame_bytes
        if self._cih.storage_bits == 12:
            frame = unpack_12bit(self._file.read(offset, self._frame_bytes))
        else:
            frame = self._file.read(offset, self._shape[0] * self._shape[1], self._dtype.newbyteorder("<"))
        return frame.reshape(self._shape).astype(self._dtype, copy=False)

    def close(self) -> None:
        self._file.close()
