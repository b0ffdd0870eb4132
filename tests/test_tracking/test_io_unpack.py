"""12-bit unpacking (Photron MRAW / Phantom P12) against a bit-by-bit reference."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays
from io_files import pack_12bit, unpack_12bit_reference

from tracking.io._rawfile import unpack_12bit


@settings(max_examples=30, deadline=None)
@given(arrays(np.uint8, st.integers(1, 200).map(lambda k: 3 * k)))
def test_unpack_matches_bitwise_reference(packed: np.ndarray) -> None:
    np.testing.assert_array_equal(unpack_12bit(packed), unpack_12bit_reference(packed))


@settings(max_examples=30, deadline=None)
@given(arrays(np.uint16, st.integers(1, 200).map(lambda k: 2 * k), elements=st.integers(0, 4095)))
def test_pack_then_unpack_is_identity(pixels: np.ndarray) -> None:
    packed = np.frombuffer(pack_12bit(pixels), dtype=np.uint8)
    np.testing.assert_array_equal(unpack_12bit(packed), pixels)


def test_unpack_of_a_strided_slice() -> None:
    """A frame cut out of a larger buffer (not C-contiguous) unpacks the same."""
    packed = np.arange(60, dtype=np.uint8)
    np.testing.assert_array_equal(unpack_12bit(packed[::2]), unpack_12bit_reference(packed[::2].copy()))
