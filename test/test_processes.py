"""The process-group launcher: a stop leaves nothing of the group behind."""

import os
import signal
import subprocess
import sys
import time

import pytest

from liepc_guidance.processes import (
    CPU_AFFINITY_ENV,
    EchoedProcess,
    ProcessGroup,
    cpu_affinity,
    cpu_seconds,
    lockstep_cpus,
    read_rss_kb,
)

# A leader that ignores SIGINT and starts a grandchild that ignores SIGINT and SIGTERM,
# then prints the grandchild's pid.
STUBBORN = """
import signal, subprocess, sys, time
signal.signal(signal.SIGINT, signal.SIG_IGN)
child = subprocess.Popen([sys.executable, "-c",
    "import signal, time; signal.signal(signal.SIGINT, signal.SIG_IGN); "
    "signal.signal(signal.SIGTERM, signal.SIG_IGN); time.sleep(60)"])
print(child.pid, flush=True)
time.sleep(60)
"""


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    # a zombie still answers kill(0); it is gone for our purpose
    with open(f"/proc/{pid}/stat") as fh:
        return fh.read().rsplit(")", 1)[1].split()[0] != "Z"


def test_stop_escalates_and_kills_the_whole_group():
    proc = ProcessGroup([sys.executable, "-c", STUBBORN], stdout=subprocess.PIPE, text=True)
    grandchild = int(proc.stdout.readline())
    assert os.getpgid(grandchild) == proc.pid  # the grandchild is in the leader's group
    late = []
    code = proc.stop(((signal.SIGINT, 0.5), (signal.SIGTERM, 5.0)), on_timeout=late.append)
    proc.stdout.close()
    assert late == [signal.SIGINT]  # SIGINT was ignored, SIGTERM ended the leader
    assert code == -signal.SIGTERM
    deadline = time.monotonic() + 5.0
    while _alive(grandchild) and time.monotonic() < deadline:
        time.sleep(0.05)
    assert not _alive(grandchild), "the final SIGKILL to the group missed the grandchild"


def test_a_clean_exit_needs_no_signal():
    proc = ProcessGroup([sys.executable, "-c", "pass"])
    proc.wait(10)
    late = []
    assert proc.stop(on_timeout=late.append) == 0 and late == []
    assert not proc.alive()


def test_echoed_output_is_prefixed(capfd):
    proc = EchoedProcess("node", [sys.executable, "-c", "print('hello'); print('world')"])
    proc.wait(10)
    assert proc.stop() == 0
    assert capfd.readouterr().out.splitlines()[-2:] == ["[node] hello", "[node] world"]


def test_proc_readings_of_this_process():
    assert cpu_seconds(os.getpid()) > 0.0
    rss, hwm = read_rss_kb(os.getpid())
    assert 0 < rss <= hwm
    assert read_rss_kb(2**22 + 12345) == (0, 0)  # no such process


@pytest.mark.parametrize("argv", [["/no/such/program"]])
def test_a_missing_program_raises(argv):
    with pytest.raises(FileNotFoundError):
        ProcessGroup(argv)


# -- CPU affinity of node processes (issue 17: a lockstep pair on a CPU each) ---------------
def test_the_cpu_affinity_variable_is_parsed_and_a_bad_value_is_named(monkeypatch):
    monkeypatch.delenv(CPU_AFFINITY_ENV, raising=False)
    assert cpu_affinity() is None
    assert cpu_affinity(" ") is None
    cpu = min(os.sched_getaffinity(0))
    assert cpu_affinity(f"{cpu}") == {cpu}
    monkeypatch.setenv(CPU_AFFINITY_ENV, f" {cpu}, ")
    assert cpu_affinity() == {cpu}
    with pytest.raises(ValueError, match="LIEPC_CPU_AFFINITY='zero'.*CPU ids"):
        cpu_affinity("zero")
    with pytest.raises(ValueError, match=r"LIEPC_CPU_AFFINITY='4096'.*\[4096\] not available"):
        cpu_affinity("4096")
    with pytest.raises(ValueError, match="LIEPC_CPU_AFFINITY=','"):
        cpu_affinity(",")


PIN_CHILD = """
import os, subprocess, sys, threading, time
from liepc_guidance.processes import pin_process
stop = threading.Event()
early = threading.Thread(target=stop.wait)       # a thread that exists before the pin
early.start()
pin_process({CPU_ID})
late = threading.Thread(target=stop.wait)        # and one started after it
late.start()
tasks = sorted(os.sched_getaffinity(int(t)) == {CPU_ID} for t in os.listdir("/proc/self/task"))
child = subprocess.run([sys.executable, "-c", "import os; print(sorted(os.sched_getaffinity(0)))"],
                       capture_output=True, text=True, check=True).stdout.strip()
stop.set()
print(len(tasks), all(tasks), child)
"""


def test_pin_process_pins_every_thread_and_what_the_process_starts():
    cpu = max(os.sched_getaffinity(0))
    out = subprocess.run([sys.executable, "-c", PIN_CHILD.replace("CPU_ID", str(cpu))],
                         capture_output=True, text=True, check=True, timeout=60).stdout.split()
    assert int(out[0]) >= 3 and out[1] == "True"     # main + early + late, all pinned
    assert out[2] == f"[{cpu}]"


def test_lockstep_cpus_are_two_different_cpus_or_none():
    allowed = os.sched_getaffinity(0)
    pair = lockstep_cpus()
    if len(allowed) < 2:
        assert pair is None
    else:
        assert pair is not None and pair[0] != pair[1]
        assert {int(c) for c in pair} <= allowed
    one = subprocess.run(
        [sys.executable, "-c", "import os; os.sched_setaffinity(0, {min(os.sched_getaffinity(0))});"
         " from liepc_guidance.processes import lockstep_cpus; print(lockstep_cpus())"],
        capture_output=True, text=True, check=True, timeout=60).stdout.strip()
    assert one == "None"
