"""OpenSim export: the model as an ``.osim`` file, a motion as ``.mot``, activations as ``.sto``.

Nothing here imports ``opensim``: the model file is written as XML text, so
the export works without OpenSim installed (OpenSim and CasADi cannot share a
process: their bundled libraries clash; :mod:`nmsk_ocp.export.opensim_check` runs
OpenSim in a subprocess to check what is written here).

What ``subject.osim`` holds (docs/opensim.md):

* bodies ``platform`` and ``feet`` (massless: the feet move with the deck and
  carry no dynamics, as in this project's model), ``shank``, ``thigh``, ``hat``
  (both legs lumped, as the skeleton is): masses, centres of mass and
  moments of inertia are the model's own numbers at its parameter vector;
* joints: ``platform`` (ground to platform, a planar CustomJoint with the
  coordinates ``platform_x``, ``platform_y`` [m] and ``platform_pitch``
  [rad]; forward pitch positive, as the deck's), ``feet`` (a weld), and the
  pin joints ``ankle``, ``knee``, ``hip`` whose coordinates carry the same
  names, in radians, in this project's sign convention (a positive angle
  tilts the distal segment forward, toward +x: ankle dorsiflexion, knee
  extension, hip flexion); every segment frame has Y along the segment and X
  forward, so each pin turns about -Z;
* the seven muscles ``GLU RF VAS BF TA GAS SOL`` as ``Thelen2003Muscle`` or
  ``DeGrooteFregly2016Muscle`` on ``FunctionBasedPath`` s: the length is
  Menegaldo's polynomial of Table 2.2 rewritten as a
  ``MultivariatePolynomialFunction`` of the coordinates in radians (a term
  ``c x^i y^j`` in degrees becomes ``c (180/pi)^(i+j) x^i y^j``), so
  OpenSim's moment arms are ``-dL/dq`` of the same polynomial (the
  ``length_gradient`` moment arms of this project). ``max_isometric_force``
  is ``legs * Fiso``: the seven muscles stand for both legs, as
  ``T = legs * sum F r`` does here. The tendon is rigid
  (``ignore_tendon_compliance``) unless the model has ``tendon_compliance``;
* markers ``ankle``, ``knee``, ``hip``, ``head`` (the HAT top) and ``com_*``
  at the segments' centres of mass.

Example
-------
>>> import nmsk_ocp as nm
>>> from nmsk_ocp.export.opensim import osim_text
>>> text = osim_text(nm.build_model("consistent", height=1.75, mass=75.0))
>>> "<FunctionBasedPath" in text and "Thelen2003Muscle" in text
True
"""

from __future__ import annotations

import itertools
import json
import math
import os
from xml.sax.saxutils import escape

import numpy as np

from nmsk_ocp.base.errors import DataError
from nmsk_ocp.base.names import DECK, JOINT_RANGES_DEG, JOINTS, MUSCLES, SEGMENTS

#: OpenSim muscle classes a model can be exported with (``--muscle-model``).
MUSCLE_CLASSES = {"thelen2003": "Thelen2003Muscle", "degroote2016": "DeGrooteFregly2016Muscle"}
#: The coordinates of the exported model, in the order the motion file writes them.
COORDINATES = JOINTS + DECK[:3]
#: Rotational coordinates (written in degrees in a .mot, radians in the model).
ROTATIONAL = JOINTS + ("platform_pitch",)
#: Bodies, from the platform up; each segment's frame origin is its lower joint.
BODIES = ("platform", "feet") + SEGMENTS
#: The joint whose child is each segment.
SEGMENT_JOINT = dict(zip(SEGMENTS, JOINTS))
#: Shortest tendon slack length [m] written; a shorter (or negative) one shifts the path.
MIN_SLACK_LENGTH = 0.001
#: Effects the export carries over; any other effect of the model is listed as not exported.
EXPORTED_EFFECTS = ("tendon_compliance", "segment_inertia", "muscle_geometry", "electromechanical_delay",
                    "activation_nonlinearity", "activation_dynamics", "fatigue")
OSIM_VERSION = "40600"
DEG = 180.0 / math.pi
#: Coordinate ranges of the deck in the model file.
PLATFORM_RANGES = {"platform_x": (-2.0, 2.0), "platform_y": (-2.0, 2.0), "platform_pitch": (-0.7, 0.7)}
#: The posture the model opens in (the thesis's semi-squat), deg.
DEFAULT_POSTURE_DEG = {"ankle": 20.0, "knee": -40.0, "hip": 30.0}


def _num(x) -> str:
    """A float as XML text that reads back to the same double."""
    x = float(x)
    if x == 0.0:
        return "0"
    return repr(x)


def _vec(*xs) -> str:
    return " ".join(_num(x) for x in xs)


# --------------------------------------------------------------------------- the model's numbers

def model_numbers(model, p=None) -> dict:
    """Everything the model file needs, evaluated from the model at ``p`` (default ``p0``).

    Segment masses, lengths, centres of mass and inertias come from the
    model's skeleton (the Lagrangian's own symbols, effects included),
    gravity and the muscle parameters from the parameter vector with the
    effects' overrides applied. Returns a JSON-ready dict.
    """
    import casadi as ca
    p = model.p0 if p is None else np.asarray(p, float).ravel()
    seg = model.skeleton.seg
    fwd = seg.get("com_forward", (0, 0, 0))
    exprs = [ca.vertcat(*seg[k]) for k in ("mass", "length", "com", "inertia")]
    exprs += [ca.vertcat(*fwd), ca.vertcat(model.P("gravity"))]
    f = ca.Function("osim_numbers", [model.p], exprs)
    mass, length, com, inertia, forward, gravity = (np.array(v, float).ravel() for v in f(p))
    vals = model.effective_values(p)
    legs = vals["legs"]
    segments = {s: {"mass": float(mass[i]), "length": float(length[i]), "com": float(com[i]),
                    "com_forward": float(forward[i]), "inertia": float(inertia[i])}
                for i, s in enumerate(SEGMENTS)}
    muscles = {m: {k: vals[f"{m}.{k}"] for k in ("L0", "Ls", "Fiso", "alpha0")} for m in MUSCLES}
    scale = {}
    for eff in model.effects:
        if hasattr(eff, "fiso_factor"):
            ff = ca.Function("fiso_factor", [model.p], [eff.fiso_factor(model)])
            scale[eff.name] = np.array(ff(p), float).ravel()
    for i, m in enumerate(MUSCLES):
        for fac in scale.values():
            muscles[m]["Fiso"] *= float(fac[i] if fac.size > 1 else fac[0])
    return {"segments": segments, "gravity": float(gravity[0]), "legs": legs,
            "height": vals["subject.height"], "mass": vals["subject.mass"], "muscles": muscles,
            "curves": {k: vals[f"curves.{k}"] for k in ("kPE", "e0", "gammaL", "Sf", "Flen", "vmax", "e0T")},
            "activation": {k: vals[f"activation.{k}"] for k in ("tau_act", "tau_deact")}}


# --------------------------------------------------------------------------- geometry polynomials

def _exponents(dimension: int, order: int):
    """Exponent tuples in OpenSim's MultivariatePolynomialFunction order: ascending powers
    starting from the last variable, i.e. lexicographic over (x1, ..., xn) with sum <= order."""
    return [e for e in itertools.product(range(order + 1), repeat=dimension) if sum(e) <= order]


def _terms(form: str, c) -> dict:
    """Menegaldo's polynomial (geometry._poly forms) as {exponent tuple: coefficient}, degrees."""
    c = [float(v) for v in c]
    one = {"lin1": [(0,), (1,)], "quad1": [(0,), (1,), (2,)], "cub1": [(0,), (1,), (2,), (3,)]}
    two = {"quad2": [(0, 0), (1, 0), (0, 1), (2, 0), (0, 2)],
           "cub2": [(0, 0), (1, 0), (0, 1), (2, 0), (0, 2), (3, 0), (0, 3)]}
    exps = one.get(form) or two.get(form)
    if exps is None:
        raise DataError(f"unknown polynomial form {form!r}")
    out = {}
    for e, v in zip(exps, c):
        out[e] = out.get(e, 0.0) + v
    return out


def length_polynomial(muscle: str, shift: float = 0.0, table=None):
    """The muscle's length polynomial in radians: ``(coordinates, dimension, order, coefficients)``.

    ``coefficients`` are in MultivariatePolynomialFunction order; ``shift`` [m]
    is added to the constant term (see :data:`MIN_SLACK_LENGTH`).
    """
    if table is None:
        from nmsk_ocp.physics.geometry import load_geometry_table
        table = load_geometry_table()
    entry = table["muscles"][muscle]
    coords = list(entry["coords"])
    terms = _terms(entry["length"]["form"], entry["length"]["coef"])
    dim = len(coords)
    order = max(sum(e) for e in terms)
    coef = []
    for e in _exponents(dim, order):
        k = sum(e)
        coef.append(terms.get(e, 0.0) * DEG ** k + (shift if k == 0 else 0.0))
    return coords, dim, order, coef


def evaluate_length_polynomial(coef, dimension, order, x) -> float:
    """Value of a MultivariatePolynomialFunction (OpenSim's coefficient order) at ``x`` (numpy; tests)."""
    x = np.asarray(x, float).ravel()
    return float(sum(c * np.prod(x ** np.array(e)) for c, e in zip(coef, _exponents(dimension, order))))


# --------------------------------------------------------------------------- XML

def _frame(name, parent_path, translation=(0, 0, 0), orientation=(0, 0, 0), geometry="") -> str:
    return (f'<PhysicalOffsetFrame name="{name}">'
            f"<socket_parent>{parent_path}</socket_parent>"
            f"{geometry}"
            f"<translation>{_vec(*translation)}</translation>"
            f"<orientation>{_vec(*orientation)}</orientation>"
            "</PhysicalOffsetFrame>")


def _coordinate(name, default, lo, hi, motion_type=None) -> str:
    return (f'<Coordinate name="{name}">'
            f"<default_value>{_num(default)}</default_value>"
            "<default_speed_value>0</default_speed_value>"
            f"<range>{_vec(lo, hi)}</range>"
            "<clamped>false</clamped><locked>false</locked>"
            "</Coordinate>")


def _color(r, g, b, opacity=1.0) -> str:
    return f"<Appearance><opacity>{_num(opacity)}</opacity><color>{_vec(r, g, b)}</color></Appearance>"


def _body(name, mass, com, inertia, components="") -> str:
    Izz = float(inertia)
    # planar motion turns about Z only; Ixx = Izz and a small Iyy keep the tensor physical
    return (f'<Body name="{name}">' + (f"<components>{components}</components>" if components else "")
            + f"<mass>{_num(mass)}</mass><mass_center>{_vec(*com)}</mass_center>"
            f"<inertia>{_vec(Izz, 0.1 * Izz, Izz, 0, 0, 0)}</inertia></Body>")


def _segment_geometry(seg, length, radius, rgb) -> str:
    """A cylinder along the segment (Y), at half its length, in an offset frame of the body."""
    cyl = (f'<Cylinder name="{seg}_geometry"><socket_frame>..</socket_frame>{_color(*rgb)}'
           f"<radius>{_num(radius)}</radius><half_height>{_num(length / 2)}</half_height></Cylinder>")
    return _frame(f"{seg}_centre", "..", (0, length / 2, 0), (0, 0, 0),
                  f"<attached_geometry>{cyl}</attached_geometry>")


def _pin(name, parent, parent_at, child) -> str:
    flip = (0, math.pi, 0)      # the pin turns about -Z of the segment frames: forward tilt positive
    lo, hi = (math.radians(v) for v in JOINT_RANGES_DEG[name])
    return (f'<PinJoint name="{name}">'
            f"<socket_parent_frame>{parent}_offset</socket_parent_frame>"
            f"<socket_child_frame>{child}_offset</socket_child_frame>"
            f"<coordinates>{_coordinate(name, math.radians(DEFAULT_POSTURE_DEG[name]), lo, hi)}</coordinates>"
            "<frames>"
            + _frame(f"{parent}_offset", f"/bodyset/{parent}", parent_at, flip)
            + _frame(f"{child}_offset", f"/bodyset/{child}", (0, 0, 0), flip)
            + "</frames></PinJoint>")


def _platform_joint() -> str:
    def axis(name, coord, vec):
        fn = ('<LinearFunction name="function"><coefficients>1 0</coefficients></LinearFunction>'
              if coord else '<Constant name="function"><value>0</value></Constant>')
        return (f'<TransformAxis name="{name}"><coordinates>{coord}</coordinates>'
                f"<axis>{_vec(*vec)}</axis>{fn}</TransformAxis>")
    coords = "".join(_coordinate(c, 0.0, *PLATFORM_RANGES[c]) for c in ("platform_pitch", "platform_x", "platform_y"))
    return ('<CustomJoint name="platform">'
            "<socket_parent_frame>ground_offset</socket_parent_frame>"
            "<socket_child_frame>platform_offset</socket_child_frame>"
            f"<coordinates>{coords}</coordinates>"
            "<frames>" + _frame("ground_offset", "/ground") + _frame("platform_offset", "/bodyset/platform")
            + "</frames><SpatialTransform>"
            # forward pitch (toward +x) turns about -Z; the translations are along ground's X and Y
            + axis("rotation1", "platform_pitch", (0, 0, -1)) + axis("rotation2", "", (1, 0, 0))
            + axis("rotation3", "", (0, 1, 0)) + axis("translation1", "platform_x", (1, 0, 0))
            + axis("translation2", "platform_y", (0, 1, 0)) + axis("translation3", "", (0, 0, 1))
            + "</SpatialTransform></CustomJoint>")


def _muscle(name, cls, path_coords, poly, prm, numbers, compliant) -> str:
    coords, dim, order, coef = poly
    paths = " ".join(f"/jointset/{c}/{c}" for c in path_coords)
    path = (f'<FunctionBasedPath name="path"><coordinate_paths>{paths}</coordinate_paths>'
            f"<length_function><MultivariatePolynomialFunction name=\"{name}_length\">"
            f"<coefficients>{_vec(*coef)}</coefficients><dimension>{dim}</dimension><order>{order}</order>"
            "</MultivariatePolynomialFunction></length_function></FunctionBasedPath>")
    cur, act = numbers["curves"], numbers["activation"]
    common = (f"<max_isometric_force>{_num(prm['Fmax'])}</max_isometric_force>"
              f"<optimal_fiber_length>{_num(prm['L0'])}</optimal_fiber_length>"
              f"<tendon_slack_length>{_num(prm['Ls'])}</tendon_slack_length>"
              f"<pennation_angle_at_optimal>{_num(prm['alpha0'])}</pennation_angle_at_optimal>"
              f"<max_contraction_velocity>{_num(cur['vmax'])}</max_contraction_velocity>")
    if cls == "Thelen2003Muscle":
        extra = (f"<activation_time_constant>{_num(act['tau_act'])}</activation_time_constant>"
                 f"<deactivation_time_constant>{_num(act['tau_deact'])}</deactivation_time_constant>"
                 f"<FmaxTendonStrain>{_num(cur['e0T'])}</FmaxTendonStrain>"
                 f"<FmaxMuscleStrain>{_num(cur['e0'])}</FmaxMuscleStrain>"
                 f"<KshapeActive>{_num(cur['gammaL'])}</KshapeActive>"
                 f"<KshapePassive>{_num(cur['kPE'])}</KshapePassive>"
                 f"<Af>{_num(cur['Sf'])}</Af>"
                 f"<Flen>{_num(cur['Flen'])}</Flen>"
                 "<fv_linear_extrap_threshold>0.95</fv_linear_extrap_threshold>"
                 "<minimum_activation>0.01</minimum_activation>")
    else:
        extra = (f"<ignore_tendon_compliance>{'false' if compliant else 'true'}</ignore_tendon_compliance>"
                 f"<activation_time_constant>{_num(act['tau_act'])}</activation_time_constant>"
                 f"<deactivation_time_constant>{_num(act['tau_deact'])}</deactivation_time_constant>"
                 f"<passive_fiber_strain_at_one_norm_force>{_num(cur['e0'])}</passive_fiber_strain_at_one_norm_force>"
                 f"<tendon_strain_at_one_norm_force>{_num(cur['e0T'])}</tendon_strain_at_one_norm_force>")
    return (f'<{cls} name="{name}"><min_control>0.01</min_control><max_control>1</max_control>'
            f"{path}{common}{extra}</{cls}>")


def _marker(name, body, location) -> str:
    return (f'<Marker name="{name}"><socket_parent_frame>/bodyset/{body}</socket_parent_frame>'
            f"<location>{_vec(*location)}</location></Marker>")


def opensim_tendon_compliant(model, muscle_model: str) -> bool:
    """Whether OpenSim's muscles get a compliant tendon: always for Thelen2003Muscle (OpenSim
    does not implement its ``ignore_tendon_compliance``), with ``tendon_compliance`` for
    DeGrooteFregly2016Muscle (whose rigid tendon is this project's)."""
    return muscle_model == "thelen2003" or bool(model.compliant)


def slack_shifts(numbers, compliant: bool = True) -> dict:
    """Per muscle, the length [m] added to both the path and the tendon slack length so that a
    compliant tendon's slack length is at least :data:`MIN_SLACK_LENGTH` (0 for most muscles;
    VAS's is negative in the default set). With a rigid tendon only ``LMT - Ls`` matters and
    nothing is shifted."""
    if not compliant:
        return {m: 0.0 for m in numbers["muscles"]}
    return {m: max(0.0, MIN_SLACK_LENGTH - v["Ls"]) for m, v in numbers["muscles"].items()}


def osim_text(model, muscle_model: str = "thelen2003", name: str | None = None, p=None) -> str:
    """The ``.osim`` XML of ``model`` at ``p`` (see the module docstring)."""
    if muscle_model not in MUSCLE_CLASSES:
        raise DataError(f"muscle model must be one of {', '.join(MUSCLE_CLASSES)}, got {muscle_model!r}")
    from nmsk_ocp.physics.geometry import load_geometry_table
    cls = MUSCLE_CLASSES[muscle_model]
    nb = model_numbers(model, p)
    table = load_geometry_table()
    seg = nb["segments"]
    H = nb["height"]
    name = name or f"nmsk_{model.parameters.name}"
    colours = {"shank": (0.85, 0.75, 0.6), "thigh": (0.8, 0.7, 0.55), "hat": (0.75, 0.65, 0.5)}
    radii = {"shank": 0.035, "thigh": 0.05, "hat": 0.11}
    # the deck and the feet are drawn only: a slab under the feet, the feet a box (Winter's
    # foot: length 0.152 H, ankle height 0.039 H, the ankle a quarter of the foot from the heel)
    foot_l, foot_h = 0.152 * H, 0.039 * H
    plate = (f'<Brick name="deck_geometry"><socket_frame>..</socket_frame>{_color(0.5, 0.55, 0.6)}'
             f"<half_lengths>{_vec(0.4, 0.01, 0.3)}</half_lengths></Brick>")
    plate_frame = _frame("deck_surface", "..", (0.1 * foot_l, -foot_h - 0.01, 0), (0, 0, 0),
                         f"<attached_geometry>{plate}</attached_geometry>")
    foot = (f'<Brick name="feet_geometry"><socket_frame>..</socket_frame>{_color(0.6, 0.5, 0.4)}'
            f"<half_lengths>{_vec(foot_l / 2, foot_h / 2, 0.05)}</half_lengths></Brick>")
    foot_frame = _frame("feet_centre", "..", (0.25 * foot_l, -foot_h / 2, 0), (0, 0, 0),
                        f"<attached_geometry>{foot}</attached_geometry>")
    bodies = [_body("platform", 0.0, (0, 0, 0), 0.0, components=plate_frame),
              _body("feet", 0.0, (0, 0, 0), 0.0, components=foot_frame)]
    for s in SEGMENTS:
        v = seg[s]
        bodies.append(_body(s, v["mass"], (v["com_forward"], v["com"], 0), v["inertia"],
                            components=_segment_geometry(s, v["length"], radii[s], colours[s])))
    weld = ('<WeldJoint name="feet"><socket_parent_frame>platform_offset</socket_parent_frame>'
            "<socket_child_frame>feet_offset</socket_child_frame><frames>"
            + _frame("platform_offset", "/bodyset/platform") + _frame("feet_offset", "/bodyset/feet")
            + "</frames></WeldJoint>")
    joints = [_platform_joint(), weld,
              _pin("ankle", "feet", (0, 0, 0), "shank"),
              _pin("knee", "shank", (0, seg["shank"]["length"], 0), "thigh"),
              _pin("hip", "thigh", (0, seg["thigh"]["length"], 0), "hat")]
    # DeGroote's compliant tendons are those of model.compliant_muscles (slack lengths >= 1 cm)
    shifts = slack_shifts(nb, muscle_model == "thelen2003")
    muscles = []
    for m in MUSCLES:
        v = nb["muscles"][m]
        poly = length_polynomial(m, shifts[m], table)
        prm = {"Fmax": nb["legs"] * v["Fiso"], "L0": v["L0"], "Ls": v["Ls"] + shifts[m], "alpha0": v["alpha0"]}
        muscles.append(_muscle(m, cls, poly[0], poly, prm, nb, model.compliant and m in model.compliant_muscles))
    markers = [_marker("ankle", "shank", (0, 0, 0)),
               _marker("knee", "thigh", (0, 0, 0)),
               _marker("hip", "hat", (0, 0, 0)),
               _marker("head", "hat", (0, seg["hat"]["length"], 0))]
    markers += [_marker(f"com_{s}", s, (seg[s]["com_forward"], seg[s]["com"], 0)) for s in SEGMENTS]
    notes = describe_export(model, muscle_model, nb)
    credits = escape("written by nmsk_ocp.export.opensim from " + (model.parameters.source or model.parameters.name))
    body = (f'<Model name="{escape(name)}">'
            f"<credits>{credits}</credits>"
            f"<publications>{escape('; '.join(notes['notes']))}</publications>"
            "<length_units>meters</length_units><force_units>N</force_units>"
            f"<gravity>{_vec(0, -nb['gravity'], 0)}</gravity>"
            '<Ground name="ground"></Ground>'
            f'<BodySet name="bodyset"><objects>{"".join(bodies)}</objects><groups /></BodySet>'
            f'<JointSet name="jointset"><objects>{"".join(joints)}</objects><groups /></JointSet>'
            f'<ForceSet name="forceset"><objects>{"".join(muscles)}</objects><groups /></ForceSet>'
            f'<MarkerSet name="markerset"><objects>{"".join(markers)}</objects><groups /></MarkerSet>'
            "</Model>")
    return _pretty(f'<?xml version="1.0" encoding="UTF-8" ?><OpenSimDocument Version="{OSIM_VERSION}">'
                   f"{body}</OpenSimDocument>")


def _pretty(text: str) -> str:
    """Indent the XML (one element per line) so that a person can read and diff the file."""
    from xml.dom import minidom
    return minidom.parseString(text).toprettyxml(indent="\t", encoding="UTF-8").decode("utf-8")


def describe_export(model, muscle_model, numbers=None) -> dict:
    """What the export carries over and what it does not (``export.json``)."""
    nb = numbers or model_numbers(model)
    compliant = opensim_tendon_compliant(model, muscle_model)
    shifts = {m: s for m, s in slack_shifts(nb, muscle_model == "thelen2003").items() if s > 0}
    skipped = [e.name for e in model.effects if e.name not in EXPORTED_EFFECTS]
    notes = [f"muscles: {MUSCLE_CLASSES[muscle_model]}; max_isometric_force = legs ({nb['legs']:g}) x Fiso",
             "tendon: " + ("compliant" if compliant else "rigid (ignore_tendon_compliance)")
             + (" (OpenSim's Thelen2003Muscle has no rigid tendon)" if compliant and not model.compliant else "")]
    for m, s in shifts.items():
        notes.append(f"{m}: tendon slack length {nb['muscles'][m]['Ls']:.4g} m is below {MIN_SLACK_LENGTH:g} m; "
                     f"path length and slack length both shifted by {s:.4g} m (LMT - Ls unchanged)")
    if skipped:
        notes.append(f"effects not exported (no OpenSim counterpart here): {', '.join(skipped)}")
    return {"muscle_model": muscle_model, "muscle_class": MUSCLE_CLASSES[muscle_model],
            "compliant_tendon": compliant, "length_shift_m": shifts,
            "effects_not_exported": skipped, "notes": notes}


# --------------------------------------------------------------------------- motions

def trial_motion(trial, cutoff_hz: float | None = 6.0):
    """Time and coordinate values (SI, rad) of a trial: the kinematics this project's inverse
    dynamics uses (zero-lag low-pass at ``cutoff_hz``; ``None`` or 0: the samples as recorded)."""
    if cutoff_hz:
        from nmsk_ocp.signals.processing import kinematics
        kin = kinematics(trial, cutoff_hz=cutoff_hz)
        q, deck = kin.q, kin.deck[:3]
    else:
        q, deck = np.radians(trial.angles_deg), np.asarray(trial.platform, float)
    return np.asarray(trial.time, float), dict(zip(COORDINATES, np.vstack([q, deck])))


def result_motion(result):
    """Time and coordinate values (SI, rad) of an optimal-control result (its whole grid)."""
    tr = result.trajectories
    missing = [c for c in COORDINATES if c not in tr]
    if missing:
        raise DataError(f"the result has no trajectory {', '.join(missing)}; is it an OCP result folder?")
    t = np.asarray(result.time, float)
    keep = np.concatenate([[True], np.diff(t) > 1e-12])        # a repeated time (mesh joins) written once
    return t[keep], {c: np.asarray(tr[c], float)[keep] for c in COORDINATES}, keep


def write_motion(path, time, coords) -> str:
    """A ``.mot`` of the model's coordinates: angles in degrees (``inDegrees=yes``), translations in m."""
    from nmsk_ocp.trials.storage import write_storage
    cols = {c: (np.degrees(v) if c in ROTATIONAL else np.asarray(v, float)) for c, v in coords.items()}
    write_storage(path, time, cols, in_degrees=True, name=os.path.splitext(os.path.basename(path))[0])
    return path


def write_activations(path, time, activations) -> str:
    """An ``.sto`` of the muscles' activations, labelled by their state paths ``/forceset/<M>/activation``."""
    from nmsk_ocp.trials.storage import write_storage
    cols = {f"/forceset/{m}/activation": np.asarray(activations[m], float) for m in MUSCLES}
    write_storage(path, time, cols, in_degrees=False, name="activations")
    return path


def export(model, out_dir, trial=None, result=None, muscle_model: str = "thelen2003",
           cutoff_hz: float | None = 6.0, name: str | None = None) -> dict:
    """Write ``subject.osim`` (and, with a trial or a result, ``motion.mot`` and
    ``activations.sto``) and ``export.json`` in ``out_dir``; returns the paths written.

    Parameters
    ----------
    model : Model
    out_dir : str
    trial : Trial, optional
        Its kinematics (filtered at ``cutoff_hz``, as inverse dynamics sees them) and the
        activations the model computes from its EMG.
    result : Result, optional
        An optimal-control result: its coordinates and activations.
    muscle_model : {"thelen2003", "degroote2016"}
    cutoff_hz : float or None
        Kinematics low-pass for a trial (None or 0: the recorded samples).
    """
    if trial is not None and result is not None:
        raise DataError("export a trial or a result, not both")
    os.makedirs(out_dir, exist_ok=True)
    paths = {}
    osim = os.path.join(out_dir, "subject.osim")
    with open(osim, "w", encoding="utf-8") as f:
        f.write(osim_text(model, muscle_model, name))
    paths["model"] = osim
    info = describe_export(model, muscle_model)
    info["coordinates"] = list(COORDINATES)
    info["muscles"] = list(MUSCLES)
    if trial is not None:
        t, coords = trial_motion(trial, cutoff_hz)
        A = model.activations(trial.emg, trial.dt)
        paths["motion"] = write_motion(os.path.join(out_dir, "motion.mot"), t, coords)
        paths["activations"] = write_activations(os.path.join(out_dir, "activations.sto"), t,
                                                 dict(zip(MUSCLES, A)))
        info["motion"] = {"source": trial.source or trial.name, "kinematics_cutoff_hz": cutoff_hz or None}
    elif result is not None:
        t, coords, keep = result_motion(result)
        paths["motion"] = write_motion(os.path.join(out_dir, "motion.mot"), t, coords)
        act = result.trajectories
        if all(f"activation_{m}" in act for m in MUSCLES):
            paths["activations"] = write_activations(os.path.join(out_dir, "activations.sto"), t,
                                                     {m: np.asarray(act[f"activation_{m}"])[keep] for m in MUSCLES})
        info["motion"] = {"source": result.summary.get("problem", {}).get("name", "result")}
    info["files"] = {k: os.path.basename(v) for k, v in paths.items()}
    with open(os.path.join(out_dir, "export.json"), "w") as f:
        json.dump(info, f, indent=2)
    paths["manifest"] = os.path.join(out_dir, "export.json")
    return paths


def moment_arm_difference(n: int = 41) -> dict:
    """Largest |fitted moment arm - (-dLMT/dq)| [m] per muscle and joint over an ``n``-point grid of
    each joint range, and over all (``"max"``), with the RMS over the arms that are not zero.

    OpenSim's moment arms of the exported model are ``-dL/dq`` of the length polynomials (this
    project's ``length_gradient`` arms); this is how far they are from the default fitted ones.

    >>> round(moment_arm_difference(9)["max"] * 1e3, 1) > 5.0
    True
    """
    from nmsk_ocp.physics.geometry import Geometry
    g = Geometry()
    grids = [np.linspace(*JOINT_RANGES_DEG[j], n) for j in JOINTS]
    Q = np.array(np.meshgrid(*grids, indexing="ij")).reshape(3, -1)
    N = Q.shape[1]
    fitted = np.array(g.functions["r"].map(N)(Q)).reshape(len(MUSCLES), N, len(JOINTS))
    gradient = np.array(g.functions["r_gradient"].map(N)(Q)).reshape(len(MUSCLES), N, len(JOINTS))
    d = np.abs(fitted - gradient)
    acting = (np.abs(fitted) + np.abs(gradient)) > 0
    per = {m: {j: float(d[i, :, k].max()) for k, j in enumerate(JOINTS)} for i, m in enumerate(MUSCLES)}
    return {"per_muscle": per, "max": float(d.max()), "rms": float(np.sqrt(np.mean(d[acting] ** 2)))}
