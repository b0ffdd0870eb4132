"""Writers for synthetic recordings: MJPEG AVI, multi-page TIFF, Photron MRAW + .cihx.

They write the formats the lab's cameras export, with the same pitfalls:

* AVI (MJPEG, 8-bit grey): the container carries a *playback* rate of 30 fps, never the
  recording rate, as camera exports do; the true fps is in the sidecar only. Two encoders:
  OpenCV's writer (``avi``) and the FFmpeg command line (``avi-ffmpeg``: another chroma
  layout, quality and muxer, as an export made with other software).
* TIFF (uint8 or uint16, one page per frame): ImageJ metadata with the frame interval
  (``finterval`` = 1/fps) and the pixel size in mm.
* MRAW: headerless frames (8-bit, 16-bit little-endian, or 12-bit packed big-endian, 3 bytes
  per 2 pixels, as the Photron FASTCAM exports), with a ``.cihx`` header laid out like
  Photron's (binary preamble, then the ``<cih>`` XML) giving record rate and shutter.

No function here reads files; readers live in :mod:`tracking.io`.
"""

from __future__ import annotations

import shutil
import struct
import subprocess
from pathlib import Path

import cv2
import numpy as np
import tifffile

#: playback rate that camera software writes into exported AVI containers
AVI_PLAYBACK_FPS = 30.0

#: formats and the file suffix they write
SUFFIXES = {"avi": ".avi", "avi-ffmpeg": ".avi", "tiff": ".tif", "mraw": ".mraw"}

#: FFmpeg MJPEG quality scale (-q:v, 2 best .. 31 worst) of ``write_avi_ffmpeg``
FFMPEG_MJPEG_QUALITY = 5


def _check_frames(frames: np.ndarray) -> None:
    if frames.ndim != 3 or frames.shape[0] == 0:
        raise ValueError(f"frames: expected a (n, rows, cols) stack with n >= 1, got shape "
                         f"{frames.shape}")
    if frames.dtype not in (np.uint8, np.uint16):
        raise ValueError(f"frames: expected uint8 or uint16, got {frames.dtype}")


def write_avi(frames: np.ndarray, path: Path) -> Path:
    """Write 8-bit grey frames as an MJPEG AVI whose container says 30 fps.

    FFmpeg's MJPEG encoder at its default quality (OpenCV exposes no quality setting for
    it): on the default scene a frame takes about 6 kB and decodes to within about 2 grey
    levels (mean absolute error), with the 8x8 block artefacts of real exports. Like a real
    OpenCV export, a frame of odd width or height is written without its last column or
    row (yuvj420p needs even sizes); pixel coordinates, and so the truth, stay valid.

    Parameters
    ----------
    frames : ndarray
        (n, rows, cols) uint8.
    path : Path
        Output file (``.avi``).

    Returns
    -------
    Path
        The file written.
    """
    _check_8bit(frames, path)
    rows, cols = frames.shape[1:]
    writer = cv2.VideoWriter(str(path), cv2.CAP_FFMPEG, cv2.VideoWriter_fourcc(*"MJPG"),
                             AVI_PLAYBACK_FPS, (cols, rows),
                             [cv2.VIDEOWRITER_PROP_IS_COLOR, 0])
    if not writer.isOpened():
        raise OSError(f"{path}: OpenCV could not open an MJPEG AVI writer")
    try:
        for frame in frames:
            writer.write(frame)
    finally:
        writer.release()
    return path


def _check_8bit(frames: np.ndarray, path: Path) -> None:
    _check_frames(frames)
    if frames.dtype != np.uint8:
        raise ValueError(f"{path}: an MJPEG AVI holds 8-bit frames; got {frames.dtype}. "
                         "Render with bit_depth=8, or write fmt='tiff' or 'mraw'")


def ffmpeg_executable() -> str:
    """Path of an FFmpeg binary: ``ffmpeg`` on PATH, else the one imageio-ffmpeg ships.

    Raises
    ------
    OSError
        When neither is there.
    """
    found = shutil.which("ffmpeg")
    if found:
        return found
    try:
        import imageio_ffmpeg
    except ImportError:
        raise OSError("writing an AVI with FFmpeg needs an ffmpeg binary: install FFmpeg, or "
                      "`pip install imageio-ffmpeg` (in wetimpact's [test] extra)") from None
    return imageio_ffmpeg.get_ffmpeg_exe()


def write_avi_ffmpeg(frames: np.ndarray, path: Path,
                     quality: int = FFMPEG_MJPEG_QUALITY) -> Path:
    """Write 8-bit grey frames as an MJPEG AVI with the FFmpeg command line (container: 30 fps).

    Raw grey frames are piped to ``ffmpeg -c:v mjpeg -q:v quality -pix_fmt yuvj422p``: another
    encoder set-up than OpenCV's (4:2:2 chroma instead of 4:2:0, a fixed quantiser), odd
    frame sizes kept.

    Parameters
    ----------
    frames : ndarray
        (n, rows, cols) uint8.
    path : Path
        Output file (``.avi``).
    quality : int
        FFmpeg's MJPEG quantiser scale, 2 (best) .. 31 (worst).

    Returns
    -------
    Path
        The file written.

    Raises
    ------
    OSError
        Without an ffmpeg binary (:func:`ffmpeg_executable`), or when FFmpeg fails.
    """
    _check_8bit(frames, path)
    if not (isinstance(quality, int) and 2 <= quality <= 31):
        raise ValueError(f"quality = {quality!r}: must be an integer in 2..31")
    rows, cols = frames.shape[1:]
    command = [ffmpeg_executable(), "-nostdin", "-y", "-loglevel", "error",
               "-f", "rawvideo", "-pix_fmt", "gray", "-s", f"{cols}x{rows}",
               "-r", f"{AVI_PLAYBACK_FPS:g}", "-i", "pipe:0",
               "-c:v", "mjpeg", "-q:v", str(quality), "-pix_fmt", "yuvj422p", "-an", str(path)]
    done = subprocess.run(command, input=np.ascontiguousarray(frames).tobytes(),
                          capture_output=True, check=False)
    if done.returncode != 0:
        raise OSError(f"{path}: FFmpeg failed ({done.returncode}): "
                      f"{done.stderr.decode(errors='replace').strip()[-300:]}")
    return path


def write_tiff(frames: np.ndarray, path: Path, fps: float, mm_per_px: float) -> Path:
    """Write frames as one multi-page TIFF with ImageJ frame interval and pixel size.

    Parameters
    ----------
    frames : ndarray
        (n, rows, cols) uint8 or uint16 (12-bit values are stored in uint16 as they are).
    path : Path
        Output file (``.tif``).
    fps : float
        Recording rate (frames/s), stored as ``finterval = 1 / fps`` seconds.
    mm_per_px : float
        Pixel size (mm), stored as the resolution.
    """
    _check_frames(frames)
    tifffile.imwrite(path, frames, imagej=True,
                     resolution=(1.0 / mm_per_px, 1.0 / mm_per_px),
                     metadata={"axes": "TYX", "finterval": 1.0 / fps, "unit": "mm"})
    return path


def pack_12bit(frames: np.ndarray) -> bytes:
    """Pack 12-bit values (uint16 0..4095) big-endian, 3 bytes per 2 pixels, as Photron does."""
    flat = frames.reshape(-1, 2).astype(np.uint16)
    if flat.size and int(flat.max()) > 4095:
        raise ValueError("frames: 12-bit packing needs values <= 4095")
    even, odd = flat[:, 0], flat[:, 1]
    packed = np.empty((flat.shape[0], 3), dtype=np.uint8)
    packed[:, 0] = even >> 4
    packed[:, 1] = ((even & 0xF) << 4) | (odd >> 8)
    packed[:, 2] = odd & 0xFF
    return packed.tobytes()


_CIHX_TEMPLATE = """<?xml version="1.0" encoding="UTF-8" standalone="yes" ?>
<cih>
    <fileInfo>
        <version>1.0</version>
        <date>2026/1/1</date>
        <time>00:00:00</time>
        <PDCVersion>synthetic</PDCVersion>
    </fileInfo>
    <imageFileInfo>
        <digitsOfFileNumber>6</digitsOfFileNumber>
        <fileFormat>Mraw</fileFormat>
        <resolution>
            <width>{width}</width>
            <height>{height}</height>
        </resolution>
    </imageFileInfo>
    <imageDataInfo>
        <resolution>
            <width>{width}</width>
            <height>{height}</height>
        </resolution>
        <colorInfo>
            <type>Raw</type>
            <bit>{storage_bits}</bit>
        </colorInfo>
        <effectiveBit>
            <depth>{effective_bits}</depth>
            <side>Lower</side>
        </effectiveBit>
    </imageDataInfo>
    <frameInfo>
        <recordedFrame>{n_frames}</recordedFrame>
        <totalFrame>{n_frames}</totalFrame>
        <startFrame>0</startFrame>
        <skipFrame>1</skipFrame>
    </frameInfo>
    <recordInfo>
        <recordRate>{record_rate}</recordRate>
        <shutterSpeed>{shutter_per_s}</shutterSpeed>
        <shutterSpeedNsec>{shutter_ns}</shutterSpeedNsec>
    </recordInfo>
    <deviceInfo>
        <deviceName>wetimpact synthetic camera</deviceName>
    </deviceInfo>
</cih>
"""

#: offset of the XML in a Photron .cihx (after the text banner and a binary block)
_CIHX_XML_OFFSET = 0x13C


def write_mraw(frames: np.ndarray, path: Path, fps: float, exposure_s: float,
               bit_depth: int) -> Path:
    """Write a Photron ``.mraw`` with its ``.cihx`` header beside it (same stem).

    Parameters
    ----------
    frames : ndarray
        (n, rows, cols) uint8 (written 8-bit) or uint16 (written 12-bit packed when
        ``bit_depth`` is 12, 16-bit little-endian when it is 16).
    path : Path
        Output ``.mraw`` file.
    fps : float
        Record rate (frames/s), written as ``recordRate`` (an integer in Photron files).
    exposure_s : float
        Shutter time (s), written as ``shutterSpeedNsec`` and as 1/s ``shutterSpeed``.
    bit_depth : int
        Effective bits of the data: 8 for uint8 frames, 12 or 16 for uint16 frames.

    Returns
    -------
    Path
        The ``.mraw`` file written (the header is ``path.with_suffix('.cihx')``).
    """
    _check_frames(frames)
    allowed = (8,) if frames.dtype == np.uint8 else (12, 16)
    if bit_depth not in allowed:
        raise ValueError(f"{path}: bit_depth {bit_depth} does not fit {frames.dtype} frames; "
                         f"use one of {allowed}")
    n, rows, cols = frames.shape
    if frames.dtype == np.uint8:
        storage_bits, payload = 8, frames.tobytes()
    elif bit_depth == 12:
        if (rows * cols) % 2:
            raise ValueError(f"{path}: 12-bit packing needs an even number of pixels per frame")
        storage_bits, payload = 12, pack_12bit(frames)
    else:
        storage_bits, payload = 16, frames.astype("<u2").tobytes()
    if abs(fps - round(fps)) > 1e-9:
        raise ValueError(f"{path}: Photron headers hold an integer record rate; got fps {fps}")
    path.write_bytes(payload)
    xml = _CIHX_TEMPLATE.format(width=cols, height=rows, storage_bits=storage_bits,
                                effective_bits=bit_depth, n_frames=n, record_rate=int(round(fps)),
                                shutter_per_s=int(round(1.0 / exposure_s)),
                                shutter_ns=int(round(exposure_s * 1e9))).encode("utf-8")
    banner = b"!!! This file can not be edited. !!!"
    preamble = bytearray(_CIHX_XML_OFFSET)
    preamble[: len(banner)] = banner
    preamble[0x100:0x11C] = b"CIHX" + struct.pack("<IIIIII", 1, 2, 0, 0, _CIHX_XML_OFFSET, 0)
    preamble[0x11C:0x120] = struct.pack("<I", len(xml))
    path.with_suffix(".cihx").write_bytes(bytes(preamble) + xml)
    return path
