"""A structure's model Functions kept on disk across processes (modten_design.physics.stored):
a second process solves without building the symbolic model, and gets the same numbers."""
import json
import os
import subprocess
import sys
import textwrap

import numpy as np

SCRIPT = textwrap.dedent("""
    import json, sys
    from modten_design.robot import JointSpec, Module, Robot, SegmentSpec, Tendon
    from modten_design.statics import solve_shape
    from modten_design.physics import build_model
    m = Module(JointSpec(0.024, stiffness=0.3), SegmentSpec(0.035, 0.03, 0.016))
    robot = Robot("stored", (m,) * 7, (Tendon("T1", 0.011, 0.0, 6), Tendon("T2", 0.011, 1.6, 3)),
                  gravity=(0.0, 1.0, -9.81))
    s = solve_shape(robot, tensions={"T1": 1.5, "T2": 0.4}, compiled=False)
    model = build_model(robot)
    print(json.dumps({"core_built": model._core, "tip": s.tip.tolist(),
                      "lam": s.lam.tolist(), "its": s.iterations}))
""")


def run(env):
    out = subprocess.run([sys.executable, "-c", SCRIPT], env=env, capture_output=True,
                         text=True, timeout=300)
    assert out.returncode == 0, out.stderr
    return json.loads(out.stdout.strip().splitlines()[-1])


def test_a_second_process_loads_the_model_instead_of_building_it(tmp_path):
    env = dict(os.environ, MODTEN_CODEGEN_DIR=str(tmp_path), MODTEN_STORE_MODELS="1")
    first = run(env)
    (folder,) = tmp_path.iterdir()               # one store, of this source version
    stored = sorted(p.name for p in folder.iterdir())
    assert folder.name.startswith("models-") and stored
    assert all(n.startswith("fn_") and n.endswith(".casadi") for n in stored)
    second = run(env)
    assert not second["core_built"]              # forward and system came from the disk
    assert second["tip"] == first["tip"] and second["lam"] == first["lam"]
    assert second["its"] == first["its"]
    assert sorted(p.name for p in folder.iterdir()) == stored        # nothing new written
    # switched off: built again, nothing read or written
    off = run(dict(env, MODTEN_STORE_MODELS="0", MODTEN_CODEGEN_DIR=str(tmp_path / "off")))
    assert off["core_built"] and off["tip"] == first["tip"]
    assert not (tmp_path / "off").exists()


def test_the_key_holds_the_source_digest_and_the_structure(monkeypatch, tmp_path):
    # another version of the formulas (another digest) or another structure: another file
    from modten_design.codegen.fncache import function_path
    from modten_design.physics import stored
    from modten_design.physics.model import ModelSpec
    spec = ModelSpec(4, (3,))
    key = ("physics.Model", stored.source_digest(), spec, ("forward",))
    other_code = ("physics.Model", "0" * 16, spec, ("forward",))
    other_spec = ("physics.Model", stored.source_digest(), ModelSpec(4, (2,)), ("forward",))
    paths = {function_path(k, str(tmp_path)) for k in (key, other_code, other_spec)}
    assert len(paths) == 3
    assert len(stored.source_digest()) == 16
    monkeypatch.setenv("MODTEN_STORE_MODELS", "0")
    assert not stored.enabled()
    calls = []
    fn = stored.stored_function(spec, ("x",), lambda: calls.append(1) or "built")
    assert fn == "built" and calls == [1]


def test_stored_functions_give_the_built_numbers(tmp_path, monkeypatch):
    # the same Function loaded back evaluates bit for bit as the one built in-process
    from modten_design.codegen import auto
    from modten_design.physics.model import Model, ModelSpec
    prev = auto.configure(cache_dir=str(tmp_path))
    try:
        monkeypatch.setenv("MODTEN_STORE_MODELS", "1")
        spec = ModelSpec(5, (4, 2), twist=True)
        built = Model(spec)
        fwd_b, kkt_b = built.forward, built.system((False, False), False)["KKT"]
        loaded = Model(spec)
        fwd_l, kkt_l = loaded.forward, loaded.system((False, False), False)["KKT"]
        assert built._core and not loaded._core
    finally:
        auto.configure(**prev)
    rng = np.random.default_rng(5)
    q = rng.normal(scale=0.3, size=built.q_size)
    p = rng.uniform(0.01, 0.1, size=built.p_size)
    for a, b in zip(fwd_b.call([q, p]), fwd_l.call([q, p])):
        np.testing.assert_array_equal(np.asarray(a), np.asarray(b))
    for a, b in zip(kkt_b.call([q, p]), kkt_l.call([q, p])):
        np.testing.assert_array_equal(np.asarray(a), np.asarray(b))


def test_a_fresh_model_is_built_once_when_threads_ask_at_once(monkeypatch):
    # models are shared between threads: the first uses of a lazy model from several
    # threads build the symbolic core once and all get the same Functions
    import threading

    from modten_design.physics.model import Model, ModelSpec
    monkeypatch.setenv("MODTEN_STORE_MODELS", "0")
    model = Model(ModelSpec(6, (5, 3)))
    calls = []
    build = model._build_symbols

    def counted():
        calls.append(1)
        return build()
    monkeypatch.setattr(model, "_build_symbols", counted)
    got, errors = [], []
    barrier = threading.Barrier(6)

    def use(k):
        try:
            barrier.wait()
            got.append((model.forward, model.system((False, False), False)["KKT"],
                        model.chain_system(), model.jacobian))
        except Exception as exc:            # noqa: BLE001  reported below
            errors.append(exc)
    threads = [threading.Thread(target=use, args=(k,)) for k in range(6)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert not errors and len(got) == 6 and calls == [1]
    assert all(all(a is b for a, b in zip(g, got[0])) for g in got)


def test_only_the_last_few_source_versions_keep_a_store(tmp_path, monkeypatch):
    from modten_design.codegen import auto
    from modten_design.physics import stored
    old = []
    for k in range(6):                           # stores of six older source versions
        d = tmp_path / f"models-{k:016x}"
        d.mkdir()
        (d / "fn_x.casadi").write_text("x")
        os.utime(d, (1000.0 + k, 1000.0 + k))
        old.append(d.name)
    monkeypatch.setattr(stored, "_PRUNED", set())
    prev = auto.configure(cache_dir=str(tmp_path))
    try:
        folder = stored.store_folder("f" * 16)
    finally:
        auto.configure(**prev)
    kept = sorted(p.name for p in tmp_path.iterdir())
    # this version's and the KEEP_VERSIONS most recently used others
    assert kept == sorted([os.path.basename(folder)] + old[-stored.KEEP_VERSIONS:])
