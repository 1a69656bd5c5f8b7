"""Frames as stored: lossless, one frame a chunk, and the same bytes for the same frames."""

import h5py
import numpy as np

from vantage.data.hdf5 import IMAGE_KEY, write_images


def _frames(seed: int, count: int = 6) -> np.ndarray:
    """Camera-like frames: a smooth scene, alike from frame to frame, with a few random marks each."""
    rng = np.random.default_rng(seed)
    scene = np.add.outer(np.arange(32), np.arange(32)).astype(np.uint8)[None, :, :, None] * 4
    frames = np.repeat(np.repeat(scene, count, axis=0), 3, axis=3)
    for frame in frames:
        frame[rng.integers(0, 32, 20), rng.integers(0, 32, 20)] = rng.integers(0, 256, 3, dtype=np.uint8)
    return frames


def _chunks(dataset: h5py.Dataset) -> list[bytes]:
    return [dataset.id.read_direct_chunk((i, 0, 0, 0))[1] for i in range(dataset.shape[0])]


def test_frames_are_stored_losslessly_and_compressed_a_frame_a_chunk(tmp_path):
    frames = _frames(0)
    with h5py.File(tmp_path / "a.hdf5", "w") as f:
        write_images(f.create_group("obs"), frames)
        stored = f["obs"][IMAGE_KEY]
        assert np.array_equal(stored[()], frames) and stored.chunks == (1, 32, 32, 3)
        assert sum(len(c) for c in _chunks(stored)) < frames.nbytes
        write_images(f["obs"], frames[:2])  # a second write replaces the frames
        assert f["obs"][IMAGE_KEY].shape[0] == 2


def test_the_same_frames_give_the_same_bytes_whatever_was_written_before(tmp_path):
    frames = _frames(1)
    chunks = []
    for before in (2, 3):
        with h5py.File(tmp_path / f"{before}.hdf5", "w") as f:
            write_images(f.create_group("other"), _frames(before, 12))
            write_images(f.create_group("obs"), frames)
            chunks.append(_chunks(f["obs"][IMAGE_KEY]))
    assert chunks[0] == chunks[1]
    assert (tmp_path / "2.hdf5").read_bytes() != (tmp_path / "3.hdf5").read_bytes()  # the files differ elsewhere
