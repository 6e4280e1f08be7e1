"""Real lab recordings in: ``nmsk import`` (docs/recording.md).

One module per stage, so any stage can be called on its own or replaced:

==================  ==============================================================
module              stage
==================  ==============================================================
``readers``         C3D (ezc3d), TRC, CSV, .mot/.sto, BVH
``deck_logs``       motion-base log and deck IMU CSV files
``writers``         C3D and TRC files (synthetic recordings, tests)
``channel_map``     lab labels -> the model's muscles and the marker set's names
``emg``             raw EMG -> normalized envelope e(t); channel quality checks
``markers``         marker set, gap filling, sagittal segment and joint angles
``deck_pose``       the deck's surge, heave, pitch: rigid-body fit, log, or IMU
``sync``            EMG onto the kinematics clock: trigger or foot stomp
``pipeline``        :func:`import_recording`: all of it -> trial, subject, report
``report``          the import report (Markdown) and its figures
``config``          the ``nmsk import`` YAML: keys, defaults, paths
``demo``            a synthetic lab recording with a known truth (tests, demo data)
==================  ==============================================================

Example
-------
>>> from nmsk_ocp.recording import load_import_config, import_recording
>>> result = import_recording(load_import_config("configs/import_demo.yaml"))   # doctest: +SKIP
"""

from .channel_map import ChannelMap, channel_map_from_dict, load_channel_map
from .config import load_import_config, normalize_import_config
from .deck_pose import DeckPose, deck_from_imu, deck_from_log, deck_from_markers, rigid_fit
from .markers import MarkerSet, load_markerset
from .pipeline import ImportResult, import_recording
from .readers import JointAngles, Recording, read_c3d, read_joint_angles, read_trc
from .writers import write_c3d, write_trc

__all__ = ["ChannelMap", "channel_map_from_dict", "load_channel_map", "load_import_config",
           "normalize_import_config", "DeckPose", "deck_from_imu", "deck_from_log", "deck_from_markers",
           "rigid_fit", "MarkerSet", "load_markerset", "ImportResult", "import_recording", "JointAngles",
           "Recording", "read_c3d", "read_joint_angles", "read_trc", "write_c3d", "write_trc"]
