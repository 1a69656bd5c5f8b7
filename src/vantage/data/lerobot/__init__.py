"""LeRobot datasets (format v3.0) in and out of Vantage's robomimic HDF5.

The v3.0 layout, as LeRobot records it and the Hugging Face Hub serves it::

    meta/info.json                  codebase_version "v3.0", fps, features, path templates, totals
    meta/stats.json                 per feature: min, max, mean, std, count
    meta/tasks.parquet              the task strings (pandas index ``task``) and their ``task_index``
    meta/episodes/chunk-000/file-000.parquet
                                    a row per episode: length, tasks, its data file and row range, and
                                    per camera its video file and [from_timestamp, to_timestamp)
    data/chunk-000/file-000.parquet a row per frame: every feature that is not a video
    videos/<camera>/chunk-000/file-000.mp4
                                    a camera's frames, the episodes back to back

**Export** keeps every array of a Vantage file: the camera's frames (``observation.images.<camera>``:
H.264 in an MP4, or PNG frames inside the parquet with ``images="png"``, which is lossless), the
robot's low-dim keys as ``observation.state`` and the others as ``observation.environment_state``
(each entry named ``<key>.<i>``, so an import splits them back), ``action``, ``next.reward``,
``next.done``, the simulator states as ``sim_state``, and what only Vantage reads (env_args, masks,
render provenance) under ``vantage`` in info.json, each demo's attributes and model XML in the
episode table's ``vantage/attrs`` column. Arrays keep their dtype (float64 stays float64).

**Import** writes the named camera as ``obs/agentview_image`` (the key every policy reads), cropped
to a square and resized when ``size`` is given. A folder Vantage did not write keeps its
``observation.state`` whole as ``obs/state`` and records that key as the file's low-dim input; it
has no simulator states, which training and fine-tuning do not need.

Only pyarrow and PyAV are used (the formats' own libraries): the ``lerobot`` dataset package
requires numpy ≥ 2, which robosuite's and torch's pins here do not allow.

:mod:`.layout` holds the folder's paths and names, :mod:`.writer` the export, :mod:`.reader` the import.
"""

from vantage.data.lerobot.layout import CODEBASE_VERSION, DEFAULT_CRF, ImageFormat, is_lerobot_folder
from vantage.data.lerobot.reader import LeRobotImport, import_lerobot
from vantage.data.lerobot.writer import export_lerobot

__all__ = [
    "CODEBASE_VERSION",
    "DEFAULT_CRF",
    "ImageFormat",
    "LeRobotImport",
    "export_lerobot",
    "import_lerobot",
    "is_lerobot_folder",
]
