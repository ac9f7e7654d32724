"""The lockstep floors of liepc-bench --ros: per-process counters and the ping-pong pair."""

import os
import sys
import time

from liepc_guidance.tools.bench import proc_stats, ros_harness


def test_per_step_counts_the_cpu_and_wakeups_of_a_process():
    pid = os.getpid()
    before = proc_stats.snapshot([pid])
    end = time.thread_time() + 0.05
    while time.thread_time() < end:   # 50 ms of CPU
        pass
    for _ in range(20):
        time.sleep(0.001)             # 20 wake-ups (at least)
    after = proc_stats.snapshot([pid])
    per = proc_stats.per_step(before, after, steps=10)
    assert list(per) == [before[pid].name]
    step = per[before[pid].name]
    # CPU ticks are 10 ms: 50 ms of spinning over 10 steps is 3-8 ms per step
    assert 3000 <= step["cpu_us"] <= 8000
    assert step["wakeups"] >= 2.0
    assert per == proc_stats.per_step(before, after, steps=10)
    assert proc_stats.per_step(before, after, steps=0) == {}


def test_a_thread_that_ends_between_two_samples_keeps_its_cpu():
    import subprocess

    # A child whose thread spins 1 s of CPU and ends while the main thread sleeps (a
    # child process: in this one the GIL would hold the sampling up until the thread ends).
    child = subprocess.Popen([sys.executable, "-c", (
        "import threading, time\n"
        "def spin():\n"
        "    end = time.thread_time() + 1.0\n"
        "    while time.thread_time() < end:\n"
        "        pass\n"
        "t = threading.Thread(target=spin); t.start(); t.join()\n"
        "print('done', flush=True); time.sleep(5)\n")], stdout=subprocess.PIPE, text=True)
    try:
        time.sleep(0.5)   # the interpreter started (~0.1-0.2 s), the thread spinning
        before = proc_stats.snapshot([child.pid])
        assert child.stdout.readline() == "done\n"   # the thread has ended
        after = proc_stats.snapshot([child.pid])
    finally:
        child.kill()
        child.wait()
    assert len(before[child.pid].name) > 0
    # Its CPU stays in the process's (the live threads' alone lost it: -0.3 s, a negative
    # CPU per step): the thread spent >= 0.5 s after the first sample (started < 0.5 s
    # in), less 10 ms of ticks for the ended thread's ns.
    assert after[child.pid].cpu_s - before[child.pid].cpu_s >= 0.3


def test_the_ping_pong_floor_runs_in_lockstep():
    py = [sys.executable, "-m", "liepc_guidance.tools.bench.pingpong"]
    run = ros_harness._lockstep_speed(
        [[*py, "ping", "--ros-args", "-r", "__ns:=/{ns}", "-p", "max_sim_time:=4.0"],
         [*py, "pong", "--ros-args", "-r", "__ns:=/{ns}"]], 4.0, 30.0)
    assert "stopped_early" not in run, run
    assert run["simulated_s"] > 3.0 and run["x_real_time"] > 1.0
    # both processes did work every step: a receive and a publish each
    assert {"pingpong ping", "pingpong pong"} <= set(run["per_step"])
    for name in ("pingpong ping", "pingpong pong"):
        assert run["per_step"][name]["cpu_us"] > 0
        assert run["per_step"][name]["wakeups"] > 0.5


def test_flattened_lockstep_results_name_each_process():
    run = {"x_real_time": 20.0, "per_step": {
        "sim_node": {"cpu_us": 300.0, "wakeups": 4.0, "preempted": 1.0},
        "guidance_node #2": {"cpu_us": 0.0, "wakeups": 0.0, "preempted": 0.0}}}
    flat = ros_harness._flat(run)
    assert flat == {"x_real_time": 20.0, "per_step_sim_node_cpu_us": 300.0,
                    "per_step_sim_node_wakeups": 4.0, "per_step_sim_node_preempted": 1.0}


def test_start_up_and_a_clock_going_backwards_are_not_samples():
    first, last = [], []
    assert not ros_harness._clock_sample((0.5, 0), first, last)       # start-up: t=0
    assert ros_harness._clock_sample((1.0, 10**8), first, last)       # the first step
    assert not ros_harness._clock_sample((2.0, 10**9), first, last)
    assert not ros_harness._clock_sample((3.0, 5 * 10**8), first, last)   # another plant's
    assert first == [(1.0, 10**8)] and last == [(2.0, 10**9)]
    # a first sample the probe took late (descheduled) would pair a late CPU snapshot
    # with the steps since the sample: it does not start the measurement
    first, last = [], []
    assert not ros_harness._clock_sample((1.0, 10**8), first, last, lag=0.5)
    assert first == [] and last == []
    assert ros_harness._clock_sample((1.1, 2 * 10**8), first, last, lag=0.001)
    assert not ros_harness._clock_sample((1.5, 3 * 10**8), first, last, lag=0.5)
    assert first == [(1.1, 2 * 10**8)] and last == [(1.5, 3 * 10**8)]
