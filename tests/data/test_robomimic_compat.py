"""Ecosystem proof: robomimic 0.3.0's own SequenceDataset reads what Vantage writes."""

import torch

from vantage.data.merge import merge_datasets


def test_robomimic_sequence_dataset_draws_an_image_batch(lift_default, lift_view, tmp_path):
    import robomimic.utils.obs_utils as ObsUtils
    from robomimic.utils.dataset import SequenceDataset

    merged = merge_datasets([lift_default, lift_view], tmp_path / "train.hdf5")
    ObsUtils.initialize_obs_utils_with_obs_specs(
        {"obs": {"low_dim": ["robot0_eef_pos", "robot0_eef_quat", "robot0_gripper_qpos"], "rgb": ["agentview_image"]}}
    )
    dataset = SequenceDataset(
        hdf5_path=str(merged),
        obs_keys=("agentview_image", "robot0_eef_pos", "robot0_eef_quat", "robot0_gripper_qpos"),
        dataset_keys=("actions", "rewards", "dones"),
        load_next_obs=False,
        frame_stack=1,
        seq_length=10,
        pad_frame_stack=True,
        pad_seq_length=True,
        get_pad_mask=False,
        goal_mode=None,
        hdf5_cache_mode=None,
        hdf5_use_swmr=True,
        hdf5_normalize_obs=False,
        filter_by_attribute="train",
    )
    assert dataset.n_demos == 6
    loader = torch.utils.data.DataLoader(
        dataset, batch_size=4, shuffle=True, generator=torch.Generator().manual_seed(0)
    )
    batch = next(iter(loader))
    image = batch["obs"]["agentview_image"]
    assert tuple(image.shape) == (4, 10, 48, 48, 3) and image.dtype == torch.uint8  # raw, as stored
    assert batch["actions"].shape == (4, 10, 7)
    # robomimic's own processing turns it into the CHW floats its encoders take
    processed = ObsUtils.process_obs(image.float(), obs_key="agentview_image")
    assert tuple(processed.shape) == (4, 10, 3, 48, 48)
    assert float(processed.min()) >= 0.0 and float(processed.max()) <= 1.0 and float(processed.std()) > 0
