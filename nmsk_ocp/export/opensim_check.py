"""OpenSim's own answers about an exported model, as JSON (run in a process of its own).

OpenSim and CasADi cannot be loaded in one process (their bundled libraries
clash), and ``import nmsk_ocp`` loads CasADi, so this script imports only
``opensim``, ``numpy`` and ``json`` and is run by its file path (see
:func:`run_check`, which the tests and ``nmsk export-opensim --check`` use)::

    python nmsk_ocp/export/opensim_check.py load subject.osim --json out.json
    python nmsk_ocp/export/opensim_check.py geometry subject.osim postures.json --json out.json
    python nmsk_ocp/export/opensim_check.py inverse-dynamics subject.osim motion.mot --json out.json
    python nmsk_ocp/export/opensim_check.py table motion.mot --json out.json

Each writes one JSON object (``--json``, else stdout):

* ``load``: ``initSystem`` of the model with OpenSim's log captured; the log
  lines, the warnings among them, the names of the coordinates, bodies,
  muscles and markers, the total mass.
* ``geometry``: at each posture of the JSON file (a list of mappings
  coordinate name -> value, SI and radians), every muscle's path length and
  its moment arm about each coordinate, and every marker's position in ground.
* ``inverse-dynamics``: OpenSim's InverseDynamicsTool on the motion (muscles
  excluded, no filtering), the generalized forces by column.
* ``table``: the file read as a ``TimeSeriesTable``: column labels, rows, metadata.
"""

from __future__ import annotations

if __name__ == "__main__":          # run by path: keep the package's own folder off the import path
    import os as _os
    import sys as _sys
    _here = _os.path.dirname(_os.path.abspath(__file__))
    _sys.path[:] = [p for p in _sys.path if _os.path.abspath(p or ".") != _here]

import json
import os
import sys
import tempfile


def _log_to(path):
    import opensim as osim
    osim.Logger.setLevelString("info")
    osim.Logger.removeFileSink()            # OpenSim's default sink (opensim.log in the working folder)
    osim.Logger.addFileSink(path)


def _read_log(path):
    import opensim as osim
    osim.Logger.removeFileSink()
    try:
        with open(path, encoding="utf-8", errors="replace") as f:
            return f.read().splitlines()
    except OSError:
        return []


def _names(component_list):
    return [c.getName() for c in component_list]


def load(model_path):
    import opensim as osim
    log = os.path.join(tempfile.mkdtemp(prefix="nmsk_osim_"), "opensim.log")
    _log_to(log)
    error = None
    try:
        model = osim.Model(model_path)
        state = model.initSystem()
        mass = model.getTotalMass(state)
    except Exception as e:          # noqa: BLE001 - reported, not raised: the caller decides
        error, mass, model = str(e), None, None
    lines = _read_log(log)
    out = {"log": lines, "error": error,
           "warnings": [s for s in lines if "warn" in s.lower() or "error" in s.lower()]}
    if model is not None:
        out.update(coordinates=_names(model.getCoordinateSet()), bodies=_names(model.getBodySet()),
                   joints=_names(model.getJointSet()), muscles=_names(model.getMuscles()),
                   markers=_names(model.getMarkerSet()), total_mass=mass,
                   version=osim.GetVersion() if hasattr(osim, "GetVersion") else None)
    return out


def geometry(model_path, postures_path):
    import opensim as osim
    with open(postures_path) as f:
        postures = json.load(f)
    model = osim.Model(model_path)
    state = model.initSystem()
    cs = model.getCoordinateSet()
    coords = _names(cs)
    muscles = model.getMuscles()
    mnames = _names(muscles)
    markers = model.getMarkerSet()
    out = {"coordinates": coords, "muscles": mnames, "markers": _names(markers), "postures": []}
    for post in postures:
        for name, value in post.items():
            cs.get(name).setValue(state, float(value), False)
        model.realizePosition(state)
        lengths, arms = {}, {}
        for i in range(muscles.getSize()):
            mus = muscles.get(i)
            lengths[mus.getName()] = mus.getLength(state)
            arms[mus.getName()] = {c: mus.computeMomentArm(state, cs.get(c)) for c in coords}
        pos = {}
        for i in range(markers.getSize()):
            mk = markers.get(i)
            loc = mk.getLocationInGround(state)
            pos[mk.getName()] = [loc.get(0), loc.get(1), loc.get(2)]
        out["postures"].append({"lengths": lengths, "moment_arms": arms, "markers": pos})
    return out


def inverse_dynamics(model_path, motion_path):
    import numpy as np
    import opensim as osim
    folder = tempfile.mkdtemp(prefix="nmsk_osim_id_")
    model = osim.Model(model_path)
    model.initSystem()
    table = osim.TimeSeriesTable(motion_path)
    times = table.getIndependentColumn()
    tool = osim.InverseDynamicsTool()
    tool.setModel(model)
    tool.setCoordinatesFileName(motion_path)
    tool.setLowpassCutoffFrequency(-1)
    tool.setStartTime(times[0])
    tool.setEndTime(times[-1])
    excluded = osim.ArrayStr()
    excluded.append("Muscles")
    tool.setExcludedForces(excluded)
    tool.setResultsDir(folder)
    tool.setOutputGenForceFileName("inverse_dynamics.sto")
    ok = tool.run()
    out_path = os.path.join(folder, "inverse_dynamics.sto")
    res = osim.TimeSeriesTable(out_path)
    labels = list(res.getColumnLabels())
    data = {lab: np.asarray(res.getDependentColumn(lab).to_numpy()).tolist() for lab in labels}
    return {"ok": bool(ok), "time": list(res.getIndependentColumn()), "columns": data, "file": out_path}


def table(path):
    import opensim as osim
    t = osim.TimeSeriesTable(path)
    return {"labels": list(t.getColumnLabels()), "rows": t.getNumRows(),
            "metadata": {k: t.getTableMetaDataAsString(k) for k in t.getTableMetaDataKeys()},
            "time": [t.getIndependentColumn()[0], t.getIndependentColumn()[-1]] if t.getNumRows() else []}


#: what this worker answers, and the file arguments each takes
CHECKS = {"load": ("model",), "geometry": ("model", "postures"), "inverse-dynamics": ("model", "motion"),
          "table": ("path",)}


def main(argv=None):
    """``WHAT FILE... [--json OUT]``: a worker's fixed calling form (the user's command is
    ``nmsk export-opensim --check``), so a plain split of the words is all the parsing it needs."""
    from types import SimpleNamespace
    words = list(sys.argv[1:] if argv is None else argv)
    out_path = None
    if "--json" in words:
        k = words.index("--json")
        out_path = words[k + 1] if k + 1 < len(words) else None
        del words[k:k + 2]
    if not words or words[0] not in CHECKS or len(words) != 1 + len(CHECKS[words[0]]):
        usage = "; ".join(f"{w} {' '.join(a.upper() for a in args)}" for w, args in CHECKS.items())
        sys.stderr.write(f"opensim_check: usage: {usage} [--json OUT]\n")
        return 2
    a = SimpleNamespace(what=words[0], json=out_path, **dict(zip(CHECKS[words[0]], words[1:])))
    if a.what == "load":
        out = load(a.model)
    elif a.what == "geometry":
        out = geometry(a.model, a.postures)
    elif a.what == "inverse-dynamics":
        out = inverse_dynamics(a.model, a.motion)
    else:
        out = table(a.path)
    text = json.dumps(out)
    if a.json:
        with open(a.json, "w") as f:
            f.write(text)
    else:
        sys.stdout.write(text + "\n")
    return 0


def script_path() -> str:
    """This file's path (run it with a Python that has ``opensim``)."""
    return os.path.abspath(__file__)


def run_check(what, *args, python=None, timeout=600):
    """Run this script in a fresh process and return its JSON answer (a dict).

    Safe to call from a process that has CasADi loaded. Raises RuntimeError
    with OpenSim's output when the subprocess fails.
    """
    import subprocess
    python = python or sys.executable
    with tempfile.TemporaryDirectory(prefix="nmsk_osim_run_") as d:
        out = os.path.join(d, "answer.json")
        # the working folder is the temporary one: OpenSim writes its opensim.log there
        proc = subprocess.run([python, "-I", script_path(), what, *[os.path.abspath(str(a)) for a in args],
                               "--json", out], capture_output=True, text=True, timeout=timeout, cwd=d)
        if proc.returncode != 0 or not os.path.exists(out):
            raise RuntimeError(f"opensim_check {what} failed (exit {proc.returncode}):\n"
                               f"{proc.stdout[-3000:]}\n{proc.stderr[-3000:]}")
        with open(out) as f:
            return json.load(f)


def opensim_available(python=None) -> bool:
    """Whether ``opensim`` imports in a fresh process of ``python``."""
    import subprocess
    python = python or sys.executable
    try:
        return subprocess.run([python, "-I", "-c", "import opensim"], capture_output=True,
                              timeout=120).returncode == 0
    except (OSError, subprocess.TimeoutExpired):
        return False


if __name__ == "__main__":
    sys.exit(main())
