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
``opensim_map``     OpenSim's column names -> the model's joints and muscles, with signs
``opensim_import``  :func:`import_opensim`: OpenSim's IK, ID, EMG envelopes -> trial, report
``input_checks``    what valid numbers can still get wrong: peak-normalised EMG, EMG floors, legs
``report``          the import report (Markdown) and its figures
``config``          the ``nmsk import`` YAML: keys, defaults, paths
``demo``            a synthetic lab recording with a known truth (tests, demo data)
==================  ==============================================================

Example
-------
>>> from nmsk_ocp.recording import load_import_config, import_recording
>>> result = import_recording(load_import_config("configs/import_demo.yaml"))   # doctest: +SKIP
"""

# Each public name is imported on first use (lazy_exports), so that checking an import config
# (:mod:`.config`) imports no NumPy or SciPy.
from nmsk_ocp.base.lazy import lazy_exports

_MODULE_NAMES = {
    "channel_map": ("ChannelMap", "channel_map_from_dict", "load_channel_map"),
    "config": ("load_import_config", "normalize_import_config"),
    "deck_pose": ("DeckPose", "deck_from_imu", "deck_from_log", "deck_from_markers", "rigid_fit"),
    "markers": ("MarkerSet", "load_markerset"),
    "pipeline": ("ImportResult", "import_recording"),
    "opensim_import": ("import_opensim",),
    "opensim_map": ("OpenSimMap", "load_opensim_map", "opensim_map_from_dict"),
    "readers": ("JointAngles", "Recording", "read_c3d", "read_joint_angles", "read_trc"),
    "writers": ("write_c3d", "write_trc"),
}
#: the stage modules (the table above)
_STAGES = ("readers", "deck_logs", "writers", "channel_map", "emg", "markers", "deck_pose", "sync", "pipeline",
          "report", "config", "opensim_map", "opensim_import", "input_checks")
#: public name -> the module that defines it (the modules themselves too)
PUBLIC = {**{m: m for m in _STAGES}, **{n: m for m, names in _MODULE_NAMES.items() for n in names}}

__all__ = ["ChannelMap", "channel_map_from_dict", "load_channel_map", "load_import_config",
           "normalize_import_config", "DeckPose", "deck_from_imu", "deck_from_log", "deck_from_markers",
           "rigid_fit", "MarkerSet", "load_markerset", "ImportResult", "import_recording", "import_opensim",
           "OpenSimMap", "load_opensim_map", "opensim_map_from_dict", "JointAngles",
           "Recording", "read_c3d", "read_joint_angles", "read_trc", "write_c3d", "write_trc"]

__getattr__, __dir__ = lazy_exports(__name__, PUBLIC, globals())
