"""The process-group launcher: a stop leaves nothing of the group behind."""

import os
import signal
import subprocess
import sys
import time

import pytest

from liepc_guidance.processes import EchoedProcess, ProcessGroup, cpu_seconds, read_rss_kb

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
