"""Generated C code: equality with the virtual machine, the C export, the cache, the fallback."""

import json
import os
import re
import shutil
import subprocess

import casadi as ca
import numpy as np
import pytest
import yaml

from nmsk_ocp import codegen
from nmsk_ocp.base.errors import DataError
from nmsk_ocp.base.result import follows_protocol
from nmsk_ocp.cli import main

HERE = os.path.dirname(os.path.abspath(__file__))
# Not allowed_skip: under CI a machine without a C compiler (or make, for the export) fails the run.
needs_cc = pytest.mark.skipif(codegen.find_compiler() is None, reason="no C compiler on this machine")
FAST = {"flags": ["-O1"]}          # small, quick compiles in tests
CHECK_FLAGS = ("-O0",)             # the check's exports: the whole model compiles in seconds
#: a model with every state of the EMG-to-activation chain (twitch lags, activation dynamics, fatigue),
#: the delay as a parameter and the fibre lengths as states
CHAIN_SECTION = {"parameters": "consistent", "height": 1.75, "mass": 75.0,
                 "effects": ["activation_dynamics", "fatigue", "electromechanical_delay", "tendon_compliance"]}


@pytest.fixture(autouse=True)
def cache(tmp_path, monkeypatch):
    """Every test gets its own empty cache; the compiler is on unless a test removes it."""
    folder = tmp_path / "cache"
    monkeypatch.setenv(codegen.CACHE_ENV, str(folder))
    monkeypatch.delenv(codegen.NO_COMPILER_ENV, raising=False)
    return folder


@pytest.fixture
def compiles(monkeypatch):
    """Counts compiler runs (a cache hit runs none)."""
    calls = []
    real = codegen.toolchain.run_compiler

    def counting(argv, cwd):
        calls.append(argv)
        return real(argv, cwd)

    monkeypatch.setattr(codegen.toolchain, "run_compiler", counting)
    return calls


def small_function():
    x, p = ca.SX.sym("x", 3), ca.SX.sym("p", 2)
    return ca.Function("small", [x, p], [ca.sin(x) * p[0] + p[1], ca.sumsqr(x)], ["x", "p"], ["y", "r"])


def entry_of(cache_folder, label):
    (entry,) = [d for d in cache_folder.iterdir() if d.name.startswith(label + "-")]
    return entry, json.loads((entry / "manifest.json").read_text())


# ---------------------------------------------------------------------------- equality with the VM
@needs_cc
@pytest.mark.parametrize("name", ["muscle_torques", "inverse_dynamics", "ode_activation", "energetics"])
def test_compiled_equals_virtual_machine(model, rng, name):
    f = model.function(name)
    c = codegen.compiled(f, FAST)
    assert c.is_a("External") and c.name_in() == f.name_in() and c.name_out() == f.name_out()
    row = codegen.compare_functions(c, f, 40, rng, model)
    assert row["max_rel"] <= 1e-12, row


@needs_cc
def test_compiled_derivatives_are_exact(model, rng):
    f = model.function("muscle_torques")
    c = codegen.compiled(f, dict(FAST, derivatives=1))
    q = ca.MX.sym("q", 3)
    a, qd = np.full(7, 0.2), np.zeros(3)
    jac_c = ca.Function("jc", [q], [ca.jacobian(c(q, qd, a, model.p0), q)])
    jac_vm = ca.Function("jv", [q], [ca.jacobian(f(q, qd, a, model.p0), q)])
    for _ in range(5):
        qv = np.radians([rng.uniform(-20, 20), rng.uniform(-90, -10), rng.uniform(0, 60)])
        Jc, Jv = np.array(jac_c(qv)), np.array(jac_vm(qv))
        assert np.max(np.abs(Jc - Jv)) <= 1e-12 * np.max(np.abs(Jv))


def test_compare_functions_sees_a_difference(model, rng):
    f = model.function("muscle_torques")
    s = f.sx_in()
    off = ca.Function("off", s, [f.call(s)[0] * (1 + 1e-9)], f.name_in(), f.name_out())
    row = codegen.compare_functions(off, f, 10, rng, model)
    assert 1e-10 < row["max_rel"] < 1e-8
    assert "NO" in codegen.format_check_table([row])


@needs_cc
@pytest.mark.parametrize("threads", [1, 2])
def test_compiled_map_shares_p_and_equals_map(model, rng, threads):
    f, n = model.function("muscle_torques"), 64
    m = codegen.compiled_map(f, n, broadcast=("p",), threads=threads, options=FAST)
    assert m.size_in(3) == (model.p0.size, 1) and m.size_in(0) == (3, n)
    q = np.radians([20.0, -40.0, 30.0])[:, None] + 0.2 * rng.standard_normal((3, n))
    qd, a = rng.standard_normal((3, n)), rng.uniform(0, 1, (7, n))
    ref = np.array(model.mapped("muscle_torques", n)(q, qd, a, model.p0))
    assert np.max(np.abs(np.array(m(q, qd, a, model.p0)) - ref)) <= 1e-12 * np.max(np.abs(ref))
    fast = codegen.fast_evaluator(m)
    assert np.max(np.abs(fast(q, qd, a, model.p0) - ref)) <= 1e-12 * np.max(np.abs(ref))
    with pytest.raises(ValueError, match="needs"):
        fast(q[:, :3], qd, a, model.p0)


# ---------------------------------------------------------------------------- the C export
@needs_cc
@pytest.mark.skipif(shutil.which("make") is None, reason="no make")
def test_export_builds_elsewhere_and_prints_the_expected_values(model, tmp_path, compiles):
    out = codegen.export_c(model, ("muscle_torques", "inverse_dynamics"), tmp_path / "exp", "nmsk_t",
                           flags=("-O1",))
    assert not out.reused and os.path.isfile(out.library)
    man = json.loads(open(out.manifest_path).read())
    assert [e["symbol"] for e in man["functions"]] == ["nmsk_t_muscle_torques", "nmsk_t_inverse_dynamics"]
    assert man["casadi_version"] == ca.__version__ and len(man["hash"]) == 64
    assert [p["name"] for p in man["parameters"]] == model.names
    # a user copies the folder (without the library) and builds it with make only
    elsewhere = tmp_path / "elsewhere"
    shutil.copytree(out.directory, elsewhere, ignore=shutil.ignore_patterns("*.so"))
    env = {"PATH": os.environ["PATH"], "CFLAGS": "-O1"}
    subprocess.run(["make"], cwd=elsewhere, env=env, check=True, capture_output=True)
    printed = subprocess.run(["./example"], cwd=elsewhere, check=True, capture_output=True, text=True).stdout
    values = [float(v) for v in re.findall(r"^tau\[\d\] = (\S+)$", printed, re.M)]
    inputs = codegen.reference_inputs(model.function("muscle_torques"), model)
    expected = np.array(model.function("muscle_torques")(*inputs.values())).ravel()
    assert len(values) == 3 and np.allclose(values, expected, rtol=1e-12, atol=0)
    assert np.allclose(man["example"]["outputs"]["tau"], expected, rtol=1e-15, atol=0)
    # the same export again: nothing regenerated or compiled
    before = len(compiles)
    again = codegen.export_c(model, ("muscle_torques", "inverse_dynamics"), tmp_path / "exp", "nmsk_t",
                             flags=("-O1",))
    assert again.reused and len(compiles) == before


@needs_cc
def test_export_with_jacobians_verifies(model, tmp_path):
    out = codegen.export_c(model, ("ode_activation",), tmp_path / "jac", "nmsk_j", jacobians=True, flags=("-O1",))
    assert out.functions == ["ode_activation", "jac_ode_activation"]
    rows = out.verify(model, n_samples=20)
    assert [r["function"] for r in rows] == out.functions
    assert all(r["max_rel"] <= codegen.CHECK_RTOL for r in rows), rows
    ext = out.function("ode_activation")            # casadi.external finds jac_nmsk_j_ode_activation
    x = ca.MX.sym("x", 6)
    J = ca.Function("J", [x], [ca.jacobian(ext(x, np.full(7, 0.1), np.zeros(9), model.p0), x)])
    x0 = np.concatenate([np.radians([20.0, -40.0, 30.0]), np.zeros(3)])
    f = model.function("ode_activation")
    Jv = ca.Function("Jv", [x], [ca.jacobian(f(x, np.full(7, 0.1), np.zeros(9), model.p0), x)])
    assert np.allclose(np.array(J(x0)), np.array(Jv(x0)), rtol=1e-12, atol=1e-12)


def test_export_rejects_bad_names(model, tmp_path):
    with pytest.raises(DataError, match="did you mean 'muscle_torques'"):
        codegen.export_c(model, ("muscle_torqes",), tmp_path / "x", compile=False)
    with pytest.raises(DataError, match="C identifier"):
        codegen.export_c(model, ("muscle_torques",), tmp_path / "x", prefix="nmsk-S1", compile=False)


# ---------------------------------------------------------------------------- the cache
@needs_cc
def test_cache_miss_then_hit(cache, compiles):
    f = small_function()
    x, p = [0.1, 0.2, 0.3], [2.0, 1.0]
    first = codegen.compiled(f, FAST)
    assert len(compiles) == 1
    entry, man = entry_of(cache, "small")
    assert man["casadi_version"] == ca.__version__ and (entry / man["library"]).is_file()
    again = codegen.compiled(small_function(), FAST)        # an equal Function built anew: same key
    assert len(compiles) == 1
    assert np.allclose(np.array(again(x, p)[0]), np.array(f(x, p)[0]), rtol=1e-15)
    assert np.allclose(np.array(first(x, p)[0]), np.array(f(x, p)[0]), rtol=1e-15)
    codegen.compiled(f, {"flags": ["-O2"]})                 # other options: another entry
    assert len(compiles) == 2


def _damage_truncate(entry, man):
    lib = entry / man["library"]
    lib.write_bytes(lib.read_bytes()[:1000])


def _damage_key(entry, man):
    man["key"] = "0" * 64
    (entry / "manifest.json").write_text(json.dumps(man))


def _damage_unloadable(entry, man):
    lib = entry / man["library"]
    lib.write_bytes(b"not a shared library")
    man["library_sha256"] = codegen.sha256_file(lib)     # checksum matches: only loading can tell
    (entry / "manifest.json").write_text(json.dumps(man))


def _damage_manifest(entry, man):
    (entry / "manifest.json").write_text("{ truncated")


@needs_cc
@pytest.mark.parametrize("damage", [_damage_truncate, _damage_key, _damage_unloadable, _damage_manifest])
def test_damaged_cache_entry_is_rebuilt(cache, compiles, damage):
    f = small_function()
    codegen.compiled(f, FAST)
    entry, man = entry_of(cache, "small")
    damage(entry, man)
    rebuilt = codegen.compiled(f, FAST)
    assert len(compiles) == 2
    x, p = [0.4, -0.2, 1.3], [1.5, -0.5]
    assert np.allclose(np.array(rebuilt(x, p)[0]), np.array(f(x, p)[0]), rtol=1e-15)
    entry2, man2 = entry_of(cache, "small")
    assert man2["key"] != "0" * 64 and codegen.sha256_file(entry2 / man2["library"]) == man2["library_sha256"]


# ---------------------------------------------------------------------------- NLPs
def _lsq_nlp(model, n=30, seed=3):
    """Fiso scales from muscle torques (data as parameters) with a Gauss-Newton hess_lag, as calibration does."""
    rng = np.random.default_rng(seed)
    f = model.function("muscle_torques")
    q = np.radians([20.0, -40.0, 30.0])[:, None] + 0.1 * rng.standard_normal((3, n))
    qd, a = rng.standard_normal((3, n)), rng.uniform(0.05, 0.5, (7, n))
    iF = [model.index[f"{m}.Fiso"] for m in ("GLU", "RF", "VAS", "BF", "TA", "GAS", "SOL")]
    B = np.zeros((model.p0.size, 7))
    B[iF, range(7)] = model.p0[iF]
    truth = model.p0 + B @ (np.linspace(0.8, 1.2, 7) - 1)
    tau = np.array(model.mapped("muscle_torques", n)(q, qd, a, truth))
    x, data = ca.MX.sym("x", 7), ca.MX.sym("data", 3 * n)
    r = ca.vec(f.map(n)(q, qd, a, ca.repmat(model.p0 + ca.mtimes(B, x - 1), 1, n)) - ca.reshape(data, 3, n))
    J = ca.jacobian(r, x)
    sigma = ca.MX.sym("sigma")
    hess = ca.Function("nlp_hess_l", {"x": x, "lam_f": sigma, "hess_gamma_x_x": sigma * ca.triu(ca.mtimes(J.T, J))},
                       ["x", "p", "lam_f", "lam_g"], ["hess_gamma_x_x"])
    opts = {"ipopt": {"print_level": 0, "sb": "yes", "tol": 1e-10}, "print_time": False, "hess_lag": hess}
    return {"x": x, "p": data, "f": 0.5 * ca.sumsqr(r) / n}, opts, tau.ravel(order="F")


@needs_cc
def test_compiled_nlpsol_matches_and_is_cached(model, compiles):
    nlp, opts, data = _lsq_nlp(model)
    args = {"x0": np.ones(7), "lbx": 0.5, "ubx": 1.5, "p": data}
    vm = ca.nlpsol("lsq", "ipopt", nlp, opts)
    r_vm = vm(**args)
    c = codegen.compiled_nlpsol("lsq", "ipopt", nlp, opts, flags=("-O1",))
    r_c = c(**args)
    assert len(compiles) == 1
    assert c.stats()["iter_count"] == vm.stats()["iter_count"] and c.stats()["success"]
    assert np.allclose(np.array(r_c["x"]).ravel(), np.linspace(0.8, 1.2, 7), atol=1e-6)
    assert np.max(np.abs(np.array(r_c["x"]) - np.array(r_vm["x"]))) <= 1e-10
    # a second build with other Ipopt settings reuses the library: they are runtime options
    opts2 = dict(opts, ipopt={"print_level": 0, "sb": "yes", "tol": 1e-6})
    codegen.compiled_nlpsol("lsq", "ipopt", nlp, opts2, flags=("-O1",))(**args)
    assert len(compiles) == 1


@needs_cc
def test_compiled_nlpsol_default_derivatives_with_constraints():
    x, p = ca.MX.sym("x", 3), ca.MX.sym("p")
    nlp = {"x": x, "p": p, "f": (x[0] - p) ** 2 + 100 * (x[1] - x[0] ** 2) ** 2 + x[2] ** 2, "g": ca.sum1(x)}
    opts = {"ipopt.print_level": 0, "print_time": False, "expand": True}
    args = {"x0": [0, 0, 0], "p": 1.0, "lbg": 1, "ubg": 1}
    r_vm = ca.nlpsol("r", "ipopt", nlp, opts)(**args)
    r_c = codegen.compiled_nlpsol("r", "ipopt", nlp, opts, flags=("-O1",))(**args)
    assert np.max(np.abs(np.array(r_c["x"]) - np.array(r_vm["x"]))) <= 1e-12


# ---------------------------------------------------------------------------- no compiler
def test_no_compiler_falls_back_with_one_notice(model, monkeypatch, capsys, tmp_path):
    monkeypatch.setenv(codegen.NO_COMPILER_ENV, "1")
    monkeypatch.setattr(codegen.toolchain, "_notice_shown", False)
    f = model.function("muscle_torques")
    assert codegen.find_compiler() is None
    assert codegen.compiled(f) is f
    m = codegen.compiled_map(f, 10)
    assert m.size_in(3) == (model.p0.size, 1) and not m.is_a("External")
    x = ca.MX.sym("x")
    solver = codegen.compiled_nlpsol("v", "ipopt", {"x": x, "f": (x - 2) ** 2}, {"ipopt.print_level": 0,
                                                                                "print_time": False})
    assert abs(float(solver(x0=0)["x"]) - 2) < 1e-8
    out = codegen.export_c(model, ("muscle_torques",), tmp_path / "nocc", "nocc")
    assert out.library is None and os.path.isfile(out.source) and os.path.isfile(out.makefile)
    notice = [line for line in capsys.readouterr().err.splitlines() if line.startswith("nmsk_ocp:")]
    assert len(notice) == 1 and "virtual machine" in notice[0]


def test_compiler_lookup_honours_cc_and_path(monkeypatch):
    monkeypatch.setattr(shutil, "which", lambda name: None)
    monkeypatch.delenv("CC", raising=False)
    assert codegen.find_compiler() is None
    monkeypatch.setattr(shutil, "which", lambda name: f"/opt/bin/{name}")
    monkeypatch.setenv("CC", "gcc -m64")
    assert codegen.find_compiler() == ["/opt/bin/gcc", "-m64"]
    monkeypatch.setenv(codegen.NO_COMPILER_ENV, "1")
    assert codegen.find_compiler() is None


# ---------------------------------------------------------------------------- config and CLI
def test_demo_config_loads():
    cfg = codegen.load_codegen_config(os.path.join(HERE, "..", "configs", "codegen_S1.yaml"))
    assert cfg.prefix == "nmsk_S1" and cfg.jacobians and "muscle_torques" in cfg.functions
    model = cfg.build_model()
    assert model.p0[model.index["subject.height"]] == pytest.approx(1.55)


def test_config_unknown_key_names_the_nearest(tmp_path, capsys):
    bad = tmp_path / "bad.yaml"
    bad.write_text("model: {parameters: consistent, hieght: 1.7}\n")
    assert main(["codegen", str(bad)]) == 2
    assert "did you mean 'height'" in capsys.readouterr().err
    bad.write_text("functoins: [muscle_torques]\n")
    with pytest.raises(DataError, match="did you mean 'functions'"):
        codegen.load_codegen_config(bad)


@needs_cc
def test_cli_export_and_check(tmp_path, capsys, monkeypatch):
    cfg = tmp_path / "cg.yaml"
    cfg.write_text(f"model: {{parameters: consistent, height: 1.75, mass: 75.0}}\n"
                   f"functions: [muscle_torques]\ndirectory: {tmp_path / 'out'}\nprefix: cli\n")
    assert main(["codegen", str(cfg)]) == 0
    assert (tmp_path / "out" / "libcli.so").is_file() and (tmp_path / "out" / "example.c").is_file()
    assert main(["codegen", "--check", "--samples", "10", str(cfg)]) == 0
    text = capsys.readouterr().out
    assert re.search(r"^muscle_torques\s+\S+\s+\S+\s+yes$", text, re.M) and "all 1 functions agree" in text
    monkeypatch.setattr(codegen.verify, "compare_functions",
                        lambda *a, **k: {"function": k.get("label", "f"), "max_abs": 1.0, "max_rel": 1e-9})
    assert main(["codegen", "--check", "--samples", "10", str(cfg)]) == 1
    assert "FAILED" in capsys.readouterr().out


def test_codegen_config_builds_the_model_of_ocp_and_calibrate(tmp_path):
    """One model section (muscle_model and effect values included) is one model in every command."""
    from nmsk_ocp.estimation.config import normalize_config
    from nmsk_ocp.ocp.build import build_model_from_config, config_from_dict
    subject = os.path.join(HERE, "..", "nmsk_ocp", "data", "demo", "S1", "S1.yaml")
    section = {"parameters": "consistent", "subject": os.path.abspath(subject), "muscle_model": "degroote2016",
               "effects": {"joint_damping": {"knee": 5.0}, "electromechanical_delay": {"delay": 0.08}}}
    path = tmp_path / "cg.yaml"
    path.write_text(yaml.safe_dump({"model": section, "functions": ["muscle_torques", "ode_excitation"]},
                                   sort_keys=False))
    cfg = codegen.load_codegen_config(path)
    built = cfg.build_model()
    assert built.muscle_model == "degroote2016"
    assert built.p0[built.index["joint_damping.knee"]] == 5.0
    assert built.p0[built.index["electromechanical_delay.delay"]] == 0.08
    ocp = build_model_from_config(config_from_dict(
        {"model": section, "horizon": 1.0, "goals": [{"type": "effort", "weight": 1.0}]}, base_dir=str(tmp_path)))
    flat = {("model" if k == "parameters" else k): v for k, v in section.items()}
    trial = os.path.join(HERE, "..", "nmsk_ocp", "data", "demo", "S1", "S1_squat.csv.gz")
    mc = normalize_config({**flat, "trials": [trial]}, str(tmp_path))["model_config"]
    assert cfg.model == mc
    calibrate = mc.build(subject=mc.load_subject())
    for command, other in {"ocp": ocp, "calibrate": calibrate}.items():
        assert other.names == built.names, command
        np.testing.assert_array_equal(other.p0, built.p0, err_msg=command)
        for name in ("joint_torques", "ode_excitation", "energetics"):
            f, g = built.function(name), other.function(name)
            args = list(codegen.reference_inputs(f, built).values())
            for a, b in zip(f.call(args), g.call(args)):
                np.testing.assert_array_equal(np.array(a), np.array(b), err_msg=f"{command}: {name}")


def test_codegen_config_refuses_what_every_command_refuses(tmp_path):
    path = tmp_path / "cg.yaml"
    path.write_text("model: {parameters: consistent, muscle_model: hill}\n")
    with pytest.raises(DataError, match=r"model.muscle_model = 'hill'; allowed: thesis, degroote2016"):
        codegen.load_codegen_config(path)
    path.write_text("model: {effects: [tendon_complaince]}\n")
    with pytest.raises(DataError, match="tendon_compliance"):
        codegen.load_codegen_config(path)


# ---------------------------------------------------------------------------- nmsk codegen --check
def test_check_inputs_cover_the_chain_states(rng):
    from nmsk_ocp.model.config import model_config
    model = model_config(CHAIN_SECTION).build()
    f, lay = model.function("ode_excitation"), model.layout("ode_excitation")
    assert {"twitch1", "twitch2", "activation_dynamics", "fatigue", "fibre_lengths"} <= set(lay.group_names)
    X = np.array([codegen.random_inputs(f, rng, model)[0] for _ in range(200)]).T
    for group, symbol in (("twitch1", "twitch1"), ("twitch2", "twitch2"), ("activation_dynamics", "ad"),
                          ("fatigue", "MF")):
        low, high = codegen.CHAIN_RANGES[symbol]
        rows = X[lay.slice(group)]
        assert low <= rows.min() and rows.max() <= high and rows.max() - rows.min() > 0.5 * (high - low), group
    # the reference sample holds the chain at rest: its twitch lags and activation state do not move
    ref = codegen.reference_inputs(f, model)
    xdot = lay.split(np.array(f(*ref.values())).ravel())
    for group in ("twitch1", "twitch2", "activation_dynamics"):
        np.testing.assert_allclose(xdot[group], 0.0, atol=1e-12, err_msg=group)


@needs_cc
@pytest.mark.parametrize("section, functions", [
    ({"parameters": "consistent", "height": 1.75, "mass": 75.0}, codegen.MODEL_FUNCTIONS),     # the CLI's default
    (CHAIN_SECTION, ("ode_excitation", "ode_activation", "muscle_torques")),
], ids=["default", "chain"])
def test_check_passes(section, functions):
    from nmsk_ocp.model.config import model_config
    check = codegen.check_model(model_config(section).build(), functions, n_samples=20, flags=CHECK_FLAGS)
    assert [r["function"] for r in check.rows] == list(functions) + [f"jac_{n}" for n in functions]
    assert check.ok and check.max_rel < check.rtol == codegen.CHECK_RTOL, check.text()
    assert check.text().endswith(f"all {len(check.rows)} functions agree")


@needs_cc
def test_check_fails_when_the_compiled_code_disagrees(tmp_path):
    from nmsk_ocp.model.config import model_config
    model = model_config(CHAIN_SECTION).build()
    f = model.function("ode_excitation")
    s = f.sx_in()
    planted = ca.Function("ode_excitation", s, [f.call(s)[0] * (1 + 1e-9)], f.name_in(), f.name_out())
    out = codegen.export_c({"ode_excitation": planted, "muscle_torques": model.function("muscle_torques")},
                           directory=tmp_path / "planted", prefix="planted", flags=CHECK_FLAGS)
    check = codegen.check_export(out, model, n_samples=10)
    assert check.failed == ("ode_excitation",) and not check.ok
    assert 1e-10 < check.max_rel < 1e-8
    assert re.search(r"^ode_excitation\s+\S+\s+\S+\s+NO$", check.text(), re.M)
    assert check.text().endswith("FAILED: ode_excitation")


# ---------------------------------------------------------------------------- the result protocol
@needs_cc
def test_exported_code_follows_the_result_protocol(model, tmp_path):
    out = codegen.export_c(model, ("muscle_torques",), tmp_path / "exp", "nmsk_r", jacobians=True, flags=CHECK_FLAGS)
    assert follows_protocol(out) == [] and out.success and out.status == "compiled"
    assert out.summary["functions"] == ["muscle_torques", "jac_muscle_torques"] and out.summary["compiled"]
    assert out.summary().startswith("C export nmsk_r (compiled): 2 functions")
    rows = out.table("functions")
    assert rows[0]["inputs"] == f"q 3x1, qdot 3x1, a 7x1, p {model.p0.size}x1" and rows[1]["jacobian_of"] == \
        "muscle_torques"
    assert [r["name"] for r in out.table("parameters")] == model.names
    with pytest.raises(DataError, match="did you mean 'functions'"):
        out.table("function")
    assert out.save(tmp_path / "copy") == str(tmp_path / "copy" / "manifest.json")
    copy = codegen.ExportedCode.load(tmp_path / "copy")
    assert copy.summary == out.summary and copy.summary() == out.summary()
    assert copy.directory != out.directory and copy.table("functions") == rows
    args = list(codegen.reference_inputs(model.function("muscle_torques"), model).values())
    assert np.array_equal(np.array(copy.function("muscle_torques")(*args)),
                          np.array(model.function("muscle_torques")(*args)))
    os.remove(copy.header)
    assert not copy.success and copy.status == "incomplete: nmsk_r.h missing"
    with pytest.raises(DataError, match="no export manifest"):
        codegen.ExportedCode.load(tmp_path)


def test_an_export_without_compiling_follows_the_protocol(model, tmp_path):
    out = codegen.export_c(model, ("inverse_dynamics",), tmp_path / "src", "nmsk_s", compile=False)
    assert follows_protocol(out) == [] and out.success and out.status == "not compiled"
    out.save(tmp_path / "copy")
    again = codegen.ExportedCode.load(tmp_path / "copy")
    assert again.library is None and again.summary == out.summary and not again.summary["compiled"]
