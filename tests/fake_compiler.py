"""A stand-in C compiler for the tests of interrupted builds: it records its pid and
niceness, then sleeps; and a wait for a process to be gone."""
import os
import time


def slow_compiler(folder):
    """(path of the fake compiler script, the file it writes "pid niceness" to, atomically,
    once it runs) in ``folder``; run it as ``$CC = "python slow_cc.py"``."""
    pidfile = folder / "cc.pid"
    fake_cc = folder / "slow_cc.py"
    fake_cc.write_text("import os, time\n"
                       f"open({str(pidfile) + '.part'!r}, 'w').write("
                       "f'{os.getpid()} {os.nice(0)}')\n"
                       f"os.replace({str(pidfile) + '.part'!r}, {str(pidfile)!r})\n"
                       "time.sleep(120)\n")
    return fake_cc, pidfile


def compiler_pid(pidfile):
    """(pid, niceness) the fake compiler recorded."""
    pid, nice = pidfile.read_text().split()
    return int(pid), int(nice)


def gone(pid, timeout=15.0):
    """True once process ``pid`` no longer exists (within ``timeout`` s)."""
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        try:
            os.kill(pid, 0)
        except ProcessLookupError:
            return True
        time.sleep(0.05)
    return False
