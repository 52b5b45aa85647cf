"""compiled="auto": the switch from casadi's virtual machine to compiled C, built in a
separate low-priority process (modten_design.codegen.auto)."""
import math
import os
import shutil
import signal
import subprocess
import sys
import textwrap
import time

import numpy as np
import pytest

from fake_compiler import compiler_pid, gone, slow_compiler
from modten_design.codegen import auto
from modten_design.robot import JointSpec, Module, Robot, SegmentSpec, Tendon
from modten_design.statics import solve_shape

H, L, RSEG, RT = 0.024, 0.035, 0.016, 0.011


def make_robot(n=2, k=0.3, gravity=(0.0, 1.0, -9.81)):
    m = Module(JointSpec(H, stiffness=k), SegmentSpec(L, 0.03, RSEG))
    tendons = tuple(Tendon(f"T{j + 1}", RT, math.radians(a), n - 1)
                    for j, a in enumerate((0, 90, 180, 270)))
    return Robot("test", (m,) * n, tendons, gravity=gravity)


@pytest.fixture
def fresh_auto(tmp_path):
    """Every compiled="auto" record forgotten, a private library cache; restored after."""
    prev = auto.configure(reset=True, cache_dir=str(tmp_path))
    yield tmp_path
    auto.configure(reset=True, **prev)


def _entry(robot, after, **kw):
    from modten_design.physics import build_model
    auto.configure(after=after)
    model = build_model(robot, **kw)
    sysd = model.system((False,) * len(robot.tendons), False)
    return auto.registry.entry(sysd["KKT"], model.forward), sysd


def _auto_loads(i):
    return {"T1": 1.0 + 0.25 * i, "T2": 0.5 + 0.1 * (i % 3)}


def test_auto_compiled_switch_gives_the_same_shapes(fresh_auto, monkeypatch):
    import warnings
    from modten_design.codegen import CompiledFunction
    if shutil.which("gcc") is None and not os.environ.get("CC"):
        pytest.skip("no C compiler")
    robot = make_robot(2)
    entry, sysd = _entry(robot, after=3)
    # solved far below the default tolerance: the VM's Newton and the compiled native one
    # (which a solve may switch to at any time) then agree to rounding, not just to tol
    tol = 1e-13
    ref = [solve_shape(robot, tensions=_auto_loads(i), compiled=False, tol=tol)
           for i in range(8)]
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        before = [solve_shape(robot, tensions=_auto_loads(i), tol=tol) for i in range(3)]
        assert entry.state in ("building", "ready")     # the 3rd solve started it
        during = []
        while entry.state == "building" and len(during) < 20000:   # solves meanwhile
            during.append(solve_shape(robot, tensions=_auto_loads(len(during) % 8),
                                      tol=tol))
            # a solve every 20 ms while it builds (dozens at least), not back to back:
            # a busy loop took a core from the build, and from the other test worker
            time.sleep(0.02)
        assert auto.wait(timeout=120)
        assert entry.state == "ready", entry.message
        kkt, fwd = entry.ready
        assert isinstance(kkt, CompiledFunction) and isinstance(fwd, CompiledFunction)
        # force control without moments: the build process made the native Newton too,
        # in the same library, and the solves use it
        assert entry.native and entry.newton is not None
        assert entry.newton.library == kkt._lib._name
        native = [solve_shape(robot, tensions=_auto_loads(i), tol=tol) for i in range(8)]
        calls = []

        def counted(*a):
            calls.append(1)
            return kkt(*a)
        monkeypatch.setattr(entry, "ready", (counted, fwd))
        after = [solve_shape(robot, tensions=_auto_loads(i), tol=tol) for i in range(8)]
    assert calls, "the solves after the build did not use the compiled model"
    for s, r in list(zip(before, ref)) + list(zip(after, ref)):
        np.testing.assert_allclose(s.lam, r.lam, rtol=0, atol=1e-12)
        np.testing.assert_allclose(s.theta, r.theta, rtol=0, atol=1e-12)
        np.testing.assert_allclose(s.pivots, r.pivots, rtol=0, atol=1e-12)
        np.testing.assert_allclose(s.tip, r.tip, rtol=0, atol=1e-12)
    for s, r in zip(native, ref):
        np.testing.assert_allclose(s.tip, r.tip, rtol=0, atol=1e-12)
        assert s._problem.native(kkt) is not None
    for i, s in enumerate(during):
        np.testing.assert_allclose(s.lam, ref[i % 8].lam, rtol=0, atol=1e-12)
    names = sorted(p.name for p in fresh_auto.iterdir())
    # libraries, their sources, the list naming them for later processes and the store of
    # model Functions; nothing half-written
    assert names and all((n.endswith((".so", ".c")) or n.startswith("models-") or
                          (n.startswith("libs_") and n.endswith(".json"))) and
                         ".tmp" not in n for n in names), names
    assert any(n.startswith("libs_") for n in names)
    # a later process finds the libraries through that list: its first solve of the
    # structure runs compiled (what a command-line call pays), with the same shape
    script = textwrap.dedent(f"""
        import math, sys
        sys.path.insert(0, {os.path.dirname(__file__)!r})
        from test_autocompile import make_robot, _auto_loads
        from modten_design.codegen import CompiledFunction, auto
        from modten_design.statics import solve_shape
        auto.configure(after=3, cache_dir={str(fresh_auto)!r})
        s = solve_shape(make_robot(2), tensions=_auto_loads(1), tol=1e-13)
        kkt = next(iter(auto.registry._entries.values())).ready[0]
        print(isinstance(kkt, CompiledFunction), repr(s.tip.tolist()))
    """)
    run = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True,
                         timeout=120, env=dict(os.environ, MODTEN_CODEGEN_DIR=str(fresh_auto)))
    assert run.returncode == 0, run.stderr
    compiled, tip = run.stdout.split(" ", 1)
    assert compiled == "True"
    np.testing.assert_allclose(eval(tip), ref[1].tip, rtol=0, atol=1e-12)
    assert _left(fresh_auto) == [n for n in names if not n.startswith("models-")]
    # the model's system dict carries no solver state
    assert set(sysd) == {"KKT", "nz", "nd", "nc", "disp_index"}


def test_auto_compiled_without_compiler_stays_on_the_vm(fresh_auto, monkeypatch, caplog):
    import logging
    import warnings
    robot = make_robot(2)
    entry, _ = _entry(robot, after=2)
    entry_twist, _ = _entry(robot, after=2, twist=True)
    monkeypatch.setenv("CC", str(fresh_auto / "no-such-compiler"))
    ref = [solve_shape(robot, tensions=_auto_loads(i), compiled=False) for i in range(6)]
    with warnings.catch_warnings(), caplog.at_level(logging.DEBUG, logger=auto.__name__):
        warnings.simplefilter("error")
        got = [solve_shape(robot, tensions=_auto_loads(i)) for i in range(3)]
        assert auto.wait(timeout=60)
        got += [solve_shape(robot, tensions=_auto_loads(i)) for i in range(3, 6)]
        for i in range(3):      # another structure: the missing compiler is not retried
            solve_shape(robot, tensions=_auto_loads(i), twist=True)
        assert auto.wait(timeout=60)
    assert entry.state == "failed" and entry.ready is None
    assert entry_twist.state == "no compiler"
    notes = [r for r in caplog.records if "compiled='auto'" in r.getMessage()]
    assert len(notes) == 1 and notes[0].levelno == logging.DEBUG
    assert "no-such-compiler" in notes[0].getMessage()
    for s, r in zip(got, ref):
        np.testing.assert_allclose(s.lam, r.lam, rtol=0, atol=1e-12)
        np.testing.assert_allclose(s.pivots, r.pivots, rtol=0, atol=1e-12)
    assert _left(fresh_auto) == []        # no temporary files, no library left


def _slow_build_script(tmp_path, cache):
    """A process that starts an auto build whose "compiler" records its pid and niceness,
    then sleeps; the script prints "building" once the compiler runs and waits."""
    fake_cc, pidfile = slow_compiler(tmp_path)
    script = textwrap.dedent(f"""
        import os, sys, time
        from modten_design.codegen import auto
        from modten_design.statics import solve_shape
        from modten_design.robot import JointSpec, Module, Robot, SegmentSpec, Tendon
        m = Module(JointSpec(0.024, stiffness=0.3), SegmentSpec(0.035, 0.03, 0.016))
        robot = Robot("exit", (m,) * 2, (Tendon("T1", 0.011, 0.0, 1),
                      Tendon("T2", 0.011, 1.5707963267948966, 1)), gravity=(0, 1, -9.81))
        auto.configure(after=1, cache_dir={str(cache)!r})
        solve_shape(robot, tensions={{"T1": 1.0, "T2": 0.5}}, twist=True)
        t = time.monotonic()
        while not os.path.exists({str(pidfile)!r}) and time.monotonic() - t < 60:
            time.sleep(0.02)
        print("building", flush=True)
        if sys.argv[1:] == ["hang"]:
            time.sleep(120)
        print("exiting")
    """)
    env = dict(os.environ, CC=f"{sys.executable} {fake_cc}")
    return script, env, pidfile


def _left(folder):
    """What a build left in the library folder, but for the stores of model Functions the
    solves keep there (``models-*``, complete files written atomically: physics.stored)."""
    left = []
    for p in folder.iterdir():
        if p.is_dir() and p.name.startswith("models-"):
            left += [f"{p.name}/{q.name}" for q in p.iterdir() if ".tmp" in q.name]
        else:
            left.append(p.name)
    return sorted(left)


def test_exit_during_an_auto_build_does_not_hang(tmp_path):
    # a "compiler" that sleeps: the interpreter must exit at once, kill it, leave no files
    cache = tmp_path / "cache"
    script, env, pidfile = _slow_build_script(tmp_path, cache)
    proc = subprocess.run([sys.executable, "-c", script], env=env, capture_output=True,
                          text=True, timeout=90, cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    assert "exiting" in proc.stdout
    pid, nice = compiler_pid(pidfile)
    assert nice == 19                             # the build runs at the lowest priority
    assert gone(pid, timeout=10.0)                             # killed and reaped, not left running
    assert _left(cache) == []             # no temporary source or library left
    assert sorted(p.name for p in tmp_path.iterdir()) == ["cache", "cc.pid", "slow_cc.py"]


@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGINT])
def test_a_signal_during_an_auto_build_stops_the_compiler(tmp_path, sig):
    cache = tmp_path / "cache"
    script, env, pidfile = _slow_build_script(tmp_path, cache)
    proc = subprocess.Popen([sys.executable, "-c", script, "hang"], env=env, cwd=tmp_path,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        assert proc.stdout.readline().strip() == "building"
        proc.send_signal(sig)
        proc.wait(timeout=30)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    pid, _ = compiler_pid(pidfile)
    assert gone(pid, timeout=10.0)
    end = time.monotonic() + 10
    while _left(cache) and time.monotonic() < end:            # the build cleans up
        time.sleep(0.05)
    assert _left(cache) == []


def test_configure_returns_and_restores_settings(tmp_path):
    prev = auto.configure(after=7, cache_dir=str(tmp_path))
    try:
        assert auto.threshold() == 7 and auto.registry.cache_dir == str(tmp_path)
    finally:
        again = auto.configure(**prev)
    assert again == {"after": 7, "cache_dir": str(tmp_path)}
    assert auto.registry.after == prev["after"]


def test_threshold_from_the_environment(monkeypatch):
    prev = auto.configure(after=None)
    try:
        monkeypatch.setenv("MODTEN_AUTO_COMPILE_AFTER", "5")
        assert auto.threshold() == 5
        monkeypatch.setenv("MODTEN_AUTO_COMPILE_AFTER", "x")
        assert auto.threshold() == auto.DEFAULT_AFTER
        monkeypatch.delenv("MODTEN_AUTO_COMPILE_AFTER")
        assert auto.threshold() == auto.DEFAULT_AFTER
    finally:
        auto.configure(**prev)


def test_cached_function_round_trip_across_processes(tmp_path):
    import casadi as ca
    from modten_design.codegen.fncache import cached_function, function_path
    x = ca.SX.sym("x", 2)
    built = []

    def build():
        built.append(1)
        return ca.Function("f", [x], [ca.sin(x) * x[0]])
    key = ("test", 2)
    f1 = cached_function(key, build, cache_dir=str(tmp_path))
    assert built == [1] and os.path.exists(function_path(key, str(tmp_path)))
    code = ("import casadi as ca, sys; from modten_design.codegen.fncache import "
            f"cached_function; f = cached_function({key!r}, lambda: sys.exit(3), "
            f"cache_dir={str(tmp_path)!r}); print(float(f([0.5, 2.0])[1]))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         timeout=120)
    assert out.returncode == 0, out.stderr            # loaded, not built again
    assert float(out.stdout) == pytest.approx(float(f1([0.5, 2.0])[1]), abs=1e-15)
    assert not [p for p in tmp_path.iterdir() if ".tmp" in p.name]
    # a damaged entry is rebuilt
    open(function_path(key, str(tmp_path)), "w").write("garbage")
    cached_function(key, build, cache_dir=str(tmp_path))
    assert built == [1, 1]


def test_sigterm_during_a_blocking_compile_stops_the_compiler(tmp_path):
    # compiled=True compiles in the foreground: SIGTERM still kills the compiler's group
    cache = tmp_path / "cache"
    fake_cc, pidfile = slow_compiler(tmp_path)
    script = textwrap.dedent(f"""
        import casadi as ca
        from modten_design.codegen import compile_library
        x = ca.SX.sym("x")
        compile_library(ca.Function("slow", [x], [x * x]), cache_dir={str(cache)!r})
    """)
    env = dict(os.environ, CC=f"{sys.executable} {fake_cc}")
    proc = subprocess.Popen([sys.executable, "-c", script], env=env, cwd=tmp_path,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        end = time.monotonic() + 60
        while not pidfile.exists() and time.monotonic() < end:
            time.sleep(0.05)
        proc.send_signal(signal.SIGTERM)
        proc.wait(timeout=30)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert proc.returncode == 143
    assert gone(compiler_pid(pidfile)[0], timeout=10.0)
    assert _left(cache) == []


def test_compiled_true_without_compiler_warns_once_and_stays_on_the_vm(fresh_auto,
                                                                       monkeypatch):
    import warnings
    robot = make_robot(2)
    monkeypatch.setenv("CC", str(fresh_auto / "no-such-compiler"))
    ref = solve_shape(robot, tensions=_auto_loads(1), compiled=False)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        got = [solve_shape(robot, tensions=_auto_loads(1), compiled=True) for _ in range(3)]
    assert len([w for w in caught if "compiled=True" in str(w.message)]) == 1
    for s in got:
        np.testing.assert_allclose(s.lam, ref.lam, rtol=0, atol=1e-12)
