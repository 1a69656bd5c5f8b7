"""robomimic's ``SequenceDataset`` for policies whose loss sees no image after a window's current step.

robomimic decodes an observation key's frame for every step of a sample's window (``frame_stack - 1 +
seq_length`` steps). ACT's windows are 20 actions long and its loss looks at one frame, Diffusion
Policy's are 16 + 1 and it looks at 2: a third of a training step went into decoding frames no loss
reads (``benchmarks/batch_loading.py`` on PickPlaceCan: ACT ``cpu`` loads a batch in 0.019 s instead
of 0.114 s and trains 1.45× faster, Diffusion Policy 1.24×, with the same losses).
:class:`ImagesToTheCurrentStep` reads the image key only up to the current step (the first
``frame_stack`` frames, with robomimic's own start padding) and every other key over the whole window,
so the frames a loss sees and the low-dim statistics are exactly what the full window gave.
"""

from __future__ import annotations

from typing import Any

from robomimic.utils.dataset import SequenceDataset


class ImagesToTheCurrentStep(SequenceDataset):
    """``SequenceDataset`` whose ``image_key`` frames stop at each window's current step."""

    def __init__(self, *args: Any, image_key: str, **kwargs: Any) -> None:
        self.image_key = image_key
        super().__init__(*args, **kwargs)

    def get_obs_sequence_from_demo(
        self, demo_id, index_in_demo, keys, num_frames_to_stack=0, seq_length=1, prefix="obs"
    ) -> dict[str, Any]:
        if self.image_key not in keys:
            return super().get_obs_sequence_from_demo(
                demo_id, index_in_demo, keys, num_frames_to_stack, seq_length, prefix
            )
        rest = tuple(k for k in keys if k != self.image_key)
        obs = super().get_obs_sequence_from_demo(demo_id, index_in_demo, rest, num_frames_to_stack, seq_length, prefix)
        frames = super().get_obs_sequence_from_demo(
            demo_id, index_in_demo, (self.image_key,), num_frames_to_stack, 1, prefix
        )
        return {**obs, self.image_key: frames[self.image_key]}
