"""SIGINT/SIGTERM end a command with one line and 130/143 and nothing half-written; an
interrupt swallowed by the optimiser is never taken for a result; a closed pipe is quiet."""
import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest

from fake_compiler import compiler_pid, gone, slow_compiler
from modten_design import interrupts
from modten_design.interrupts import Interrupted, handling_signals, raise_if_interrupted

ROOT = Path(__file__).resolve().parents[1]
EXAMPLES = ROOT / "examples"


@pytest.fixture(autouse=True)
def _clean_flag():
    interrupts.clear()
    yield
    interrupts.clear()


def test_ipopt_statuses_after_an_interrupt_are_not_results():
    raise_if_interrupted({"return_status": "Solve_Succeeded"})
    raise_if_interrupted({"return_status": "NonIpopt_Exception_Thrown"})  # no signal: a bug
    with pytest.raises(Interrupted) as info:
        raise_if_interrupted({"return_status": "User_Requested_Stop"})
    assert info.value.exit_status == 130
    interrupts._state["signal"] = signal.SIGTERM           # caught, then swallowed
    with pytest.raises(Interrupted) as info:
        raise_if_interrupted({"return_status": "NonIpopt_Exception_Thrown"})
    assert info.value.exit_status == 143 and info.value.signal_name == "SIGTERM"


@pytest.mark.parametrize("sig, status", [(signal.SIGINT, 130), (signal.SIGTERM, 143)])
def test_the_handler_records_the_signal_before_it_raises(sig, status):
    before = signal.getsignal(sig)
    with pytest.raises(Interrupted) as info:
        with handling_signals():
            os.kill(os.getpid(), sig)
            time.sleep(1)
    assert info.value.exit_status == status and interrupts.interrupted() == sig
    assert signal.getsignal(sig) is before


def test_held_signals_delay_delivery_to_the_end_of_the_block():
    order = []
    with pytest.raises(Interrupted):
        with handling_signals():
            with interrupts.held_signals():
                os.kill(os.getpid(), signal.SIGINT)
                order.append("inside")
            order.append("after")      # never reached: delivered on leaving the block
    assert order == ["inside"]


# ------------------------------------------------------------------ subprocesses
TASK = textwrap.dedent("""\
    robot = "robot.toml"
    [design]
    monte_carlo = 200
    [limits]
    tension_n = 10.0
    [[case]]
    name = "reach"
    gravity = false
    tensions_n = { T1 = 2.0 }
    [[case.target]]
    kind = "point"
    module = "tip"
    point_mm = [60.0, 0.0, 160.0]
    """)
ROBOT = textwrap.dedent("""\
    name = "tri"
    gravity = [0.0, 0.0, 0.0]
    n_modules = 3
    [defaults]
    joint_length_mm = 24.0
    segment_length_mm = 35.0
    segment_mass_g = 30.0
    segment_radius_mm = 16.0
    neck_mm = 5.0
    [[tendon]]
    name = "T1"
    radius_mm = 11.0
    angle_deg = 0.0
    """)


def _cli(*args, env=None, **kw):
    return subprocess.Popen([sys.executable, "-m", "modten_design.cli", *map(str, args)],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            env={**(os.environ if env is None else env), "MPLBACKEND": "Agg"},
                            **kw)


def _interrupt_after(proc, delay, sig):
    time.sleep(delay)
    if proc.poll() is None:
        proc.send_signal(sig)
    out, err = proc.communicate(timeout=120)
    return proc.returncode, out, err


def _assert_one_line(err, status):
    lines = [ln for ln in err.strip().splitlines() if not ln.startswith("[")]  # progress
    assert "Traceback" not in err, err
    assert len(lines) == 1 and "interrupted by SIG" in lines[0], err
    assert ("SIGINT" in lines[0]) == (status == 130), err


@pytest.mark.parametrize("sig, delay", [(signal.SIGINT, 1.2), (signal.SIGTERM, 1.6),
                                        (signal.SIGINT, 2.2)])
def test_an_interrupted_design_leaves_nothing_or_a_refused_folder(tmp_path, sig, delay):
    from modten_design.errors import ModtenError
    from modten_design.robot import load_robot

    (tmp_path / "robot.toml").write_text(ROBOT)
    (tmp_path / "task.toml").write_text(TASK)
    out = tmp_path / "out"
    proc = _cli("design", tmp_path / "task.toml", "-o", out, "--no-stl")
    rc, stdout, err = _interrupt_after(proc, delay, sig)
    if rc in (0, -sig):  # finished first (the signal came after main returned): whole
        if rc == 0 or out.exists():
            load_robot(out / "task_robot.toml")
        return
    assert rc == 128 + sig, (rc, err)
    _assert_one_line(err, rc)
    assert "SUCCESS" not in stdout and '"success": true' not in stdout
    files = sorted(p.name for p in out.rglob("*")) if out.exists() else []
    if files:            # a folder left behind must be refused by its readers
        with pytest.raises(ModtenError, match="incomplete|manifest"):
            load_robot(out / "task_robot.toml")
    assert not [f for f in files if f.endswith(".tmp")]


@pytest.mark.parametrize("sig, delay", [(signal.SIGTERM, 1.3), (signal.SIGINT, 1.9)])
def test_an_interrupted_fea_sweep_leaves_nothing(tmp_path, sig, delay):
    out = tmp_path / "fea"
    proc = _cli("fea", "sweep", "--necks", "3.5,4,4.5,5,5.5,6", "--quality", "coarse",
                "--max-angle-deg", "6", "-o", out, "--no-progress")
    rc, _, err = _interrupt_after(proc, delay, sig)
    if rc in (0, -sig):  # finished first (the signal came after main returned): whole
        if rc == 0 or out.exists():
            assert (out / "sweep.json").is_file()
        return
    assert rc == 128 + sig, (rc, err)
    _assert_one_line(err, rc)
    left = sorted(p.name for p in out.iterdir()) if out.exists() else []
    if left:             # e.g. the sweep's in-progress marker: the reader refuses the folder
        from modten_design.errors import ModtenError
        from modten_design.stiffness import read_fea
        with pytest.raises(ModtenError, match="incomplete|no FEA tables"):
            read_fea(out)
    assert not [n for n in left if n.endswith(".tmp")], left


#: a reader's environment for the closed-pipe commands: without the suite's switch-off of
#: compiled="auto" (conftest.py), `modten shape` loads the compiled model an earlier process
#: left in the cache, as a user's shell runs it (0.25 s a call instead of 0.43 s)
READER_ENV = {k: v for k, v in os.environ.items() if k != "MODTEN_AUTO_COMPILE_AFTER"}


def test_a_closed_pipe_is_quiet():
    for _ in range(5):
        proc = _cli("shape", EXAMPLES / "modten10.toml", "--tension", "T1=1", env=READER_ENV)
        proc.stdout.readline()
        proc.stdout.close()              # `| head -1`
        err = proc.stderr.read()
        rc = proc.wait(timeout=120)
        proc.stderr.close()
        assert rc in (0, 141), (rc, err)
        assert "Traceback" not in err and "BrokenPipe" not in err, err


def test_a_closed_pipe_through_a_shell_head():
    cmd = (f"{sys.executable} -m modten_design.cli shape {EXAMPLES / 'modten10.toml'} "
           "--tension T1=1 --json | head -3; exit ${PIPESTATUS[0]}")
    for _ in range(3):
        proc = subprocess.run(["bash", "-c", cmd], capture_output=True, text=True, timeout=120,
                              env=READER_ENV)
        assert proc.returncode in (0, 141), proc
        assert len(proc.stdout.splitlines()) == 3 and "Traceback" not in proc.stderr


@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGINT, signal.SIGKILL])
def test_a_killed_command_leaves_no_compiler_and_no_temporary_files(tmp_path, sig):
    """From the outside: a design whose statics switched to compiled code is stopped while
    the (slow, fake) compiler runs; the compiler dies with its process group and the cache
    folder holds no temporary source or library, whatever the signal (even SIGKILL, which
    no handler sees: the build process notices its parent is gone)."""
    fake_cc, pidfile = slow_compiler(tmp_path)
    cache = tmp_path / "cache"
    cache.mkdir(mode=0o700)
    (tmp_path / "robot.toml").write_text(ROBOT)
    (tmp_path / "task.toml").write_text(TASK.replace("monte_carlo = 200",
                                                     "monte_carlo = 5000"))
    env = {**os.environ, "MPLBACKEND": "Agg", "CC": f"{sys.executable} {fake_cc}",
           "MODTEN_AUTO_COMPILE_AFTER": "1", "MODTEN_CODEGEN_DIR": str(cache)}
    proc = subprocess.Popen([sys.executable, "-m", "modten_design.cli", "design",
                             str(tmp_path / "task.toml"), "-o", str(tmp_path / "out"),
                             "--no-stl", "--quiet"], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, env=env, cwd=tmp_path)
    try:
        end = time.monotonic() + 60
        while not pidfile.exists() and proc.poll() is None and time.monotonic() < end:
            time.sleep(0.05)
        assert pidfile.exists(), "the compiler never started"
        proc.send_signal(sig)
        _, err = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert proc.returncode == (128 + sig if sig != signal.SIGKILL else -signal.SIGKILL), err
    assert "Traceback" not in err
    assert gone(compiler_pid(pidfile)[0])
    end = time.monotonic() + 15
    while [p for p in cache.iterdir() if ".tmp." in p.name] and time.monotonic() < end:
        time.sleep(0.1)             # the build process cleans up after its parent went
    assert [p.name for p in cache.iterdir() if ".tmp." in p.name] == []
    assert not (tmp_path / "out").exists()


def test_an_interrupt_inside_a_finaliser_is_neither_printed_nor_lost(capsys):
    """A signal landing in a finaliser or weakref callback (seen with a garbage collection
    under SIGTERM) raises where Python only prints "Exception ignored": it is delivered
    again, raised in the command's own code, and nothing is printed."""
    class Finalised:
        def __del__(self):
            raise Interrupted(signal.SIGTERM)      # what the handler does there

    with pytest.raises(Interrupted) as info:
        with handling_signals():
            Finalised()                             # dropped at once: __del__ runs here
            for _ in range(100):                    # the signal delivered again lands here
                time.sleep(0.01)
    assert info.value.signum == signal.SIGTERM
    assert "Exception ignored" not in capsys.readouterr().err


def test_an_interrupt_delivered_again_while_the_hook_still_runs_is_not_lost(capsys,
                                                                            monkeypatch):
    """With no delay the signal sent again often arrives while the unraisable hook is still
    running (what a loaded machine does to the 5 ms delay): the handler then sends it once
    more instead of raising where it would be lost."""
    monkeypatch.setattr(interrupts, "REDELIVERY_DELAY_S", 0.0)

    class Finalised:
        def __del__(self):
            raise Interrupted(signal.SIGTERM)

    for _ in range(30):
        with pytest.raises(Interrupted):
            with handling_signals():
                Finalised()
                for _ in range(200):
                    time.sleep(0.005)
    assert "Exception ignored" not in capsys.readouterr().err


def test_casadi_swallows_ctrl_c_and_the_flag_still_tells():
    """A real SIGINT inside an IPOPT solve: casadi catches it and returns a status, and the
    flag set by our handler turns that status back into an interrupt; or (casadi on Python
    3.13) it hands the handler's exception back wrapped in a SystemError, which
    handling_signals unwraps.  Either way: an Interrupted with exit status 130."""
    import threading

    import casadi as ca

    n = 4000
    x = ca.SX.sym("x", n)
    f = ca.sum1(100 * (x[1:] - x[:-1] ** 2) ** 2 + (1 - x[:-1]) ** 2)
    solver = ca.nlpsol("slow", "ipopt", {"x": x, "f": f},
                       {"ipopt.print_level": 0, "print_time": False, "ipopt.sb": "yes",
                        "ipopt.max_iter": 100000, "ipopt.tol": 1e-300})
    with pytest.raises(Interrupted) as info:
        with handling_signals():
            threading.Timer(0.2, os.kill, (os.getpid(), signal.SIGINT)).start()
            solver(x0=[-1.2] * n)
            status = solver.stats()["return_status"]
            assert status in interrupts.INTERRUPT_STATUSES, status
            raise_if_interrupted(solver.stats())
    assert info.value.exit_status == 130


def test_a_design_after_a_swallowed_interrupt_raises(tmp_path):
    """The library itself stops: design_necks checks IPOPT's status through the flag."""
    from modten_design.design import design_task, load_task

    (tmp_path / "robot.toml").write_text(ROBOT)
    (tmp_path / "task.toml").write_text(TASK)
    task = load_task(tmp_path / "task.toml")
    with pytest.raises(Interrupted):
        with handling_signals():
            interrupts._state["signal"] = signal.SIGINT     # caught, then swallowed
            design_task(task, monte_carlo=0)
