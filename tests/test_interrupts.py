"""Ctrl-C reaches a command inside a CasADi solve: IPOPT's interface swallows the
KeyboardInterrupt (control/interrupts.py counts SIGINT so that the solve's caller raises it)."""

import os
import signal
import subprocess
import sys
import textwrap
import time

import pytest

from seater_bench.architecture import PACKAGE_DIR

CONFIG = PACKAGE_DIR.parent / "configs" / "obstacles.yaml"


@pytest.mark.slow  # a Python child with CasADi
def test_a_sigint_a_solve_swallowed_is_raised_after_it():
    script = textwrap.dedent(
        """
        import os, signal, threading
        import casadi as ca
        from seater_bench.control.interrupts import count_interrupts, interrupts, raise_if_interrupted

        count_interrupts()
        x = ca.MX.sym("x", 3000)
        f = ca.sum1(100 * (x[1:] - x[:-1] ** 2) ** 2 + (1 - x[:-1]) ** 2)
        options = {"ipopt.print_level": 0, "print_time": 0, "ipopt.sb": "yes", "ipopt.max_iter": 10**6,
                   "ipopt.tol": 1e-300, "ipopt.acceptable_iter": 0,
                   "ipopt.hessian_approximation": "limited-memory"}
        solver = ca.nlpsol("s", "ipopt", {"x": x, "f": f}, options)
        threading.Timer(1.0, os.kill, (os.getpid(), signal.SIGINT)).start()
        before = interrupts()
        solver(x0=-1.2)
        print("solve returned", solver.stats()["return_status"], flush=True)
        try:
            raise_if_interrupted(before)
        except KeyboardInterrupt:
            print("raised", flush=True)
        """
    )
    done = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=120)
    assert "solve returned NonIpopt_Exception_Thrown" in done.stdout, (done.stdout, done.stderr[-1000:])
    assert done.stdout.strip().endswith("raised"), done.stdout


@pytest.mark.slow  # an NMPC run in a fresh process, interrupted mid-run
def test_ctrl_c_ends_run_within_a_second_even_inside_ipopt():
    process = subprocess.Popen(
        [sys.executable, "-m", "seater_bench", "run", str(CONFIG), "--dt", "0.05", "--horizon", "60"],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        text=True,
        start_new_session=True,
    )
    try:
        time.sleep(8)  # the solvers built, the loop under way (IPOPT takes most of its time)
        assert process.poll() is None, "the run ended before it could be interrupted"
        sent = time.monotonic()
        process.send_signal(signal.SIGINT)
        _, stderr = process.communicate(timeout=30)
        took = time.monotonic() - sent
    finally:
        if process.poll() is None:
            os.killpg(process.pid, signal.SIGKILL)
            process.wait()
    assert process.returncode == 130, stderr[-2000:]
    assert took < 3, took  # 1 s on a quiet machine; a loaded one takes longer to print and exit
    assert "Traceback" not in stderr and len(stderr.strip().splitlines()) <= 3, stderr
