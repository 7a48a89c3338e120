"""The lab server (jamkit.lab) over HTTP, without a browser: what a class's page sends and gets back.

The browser half (the page filling its form, drawing the states) is tests/test_browser.py.
"""

from __future__ import annotations

import json
import os
import signal
import socket
import subprocess
import sys
import threading
import time
import urllib.error
import urllib.request
from pathlib import Path

import numpy as np
import pytest

from jamkit.cli import main
from jamkit.errors import InputError
from jamkit.lab import LAB_MU_RANGE, LAB_N_RANGE, LabSchedule, lab_request, start_lab

ROOT = Path(__file__).resolve().parent.parent
#: A lab run of seconds: the numpy kernel needs no compilation.
QUICK = LabSchedule(rho_start=0.72, rho_end=0.90, d_rho=0.045, kernel="numpy")


@pytest.mark.parametrize("form", [{"n": "10", "mu": "0"}, {"n": "2000", "mu": "10"}, {"n": 50, "mu": 0.5},
                                  {"n": " 200 ", "mu": "1e-1"}])
def test_good_requests_pass(form):
    r = lab_request(form)
    assert LAB_N_RANGE[0] <= r.n <= LAB_N_RANGE[1] and LAB_MU_RANGE[0] <= r.mu <= LAB_MU_RANGE[1]
    assert (r.n, r.mu) == (int(str(form["n"]).strip()), float(form["mu"]))


BAD_FORMS = {
    "N below the range": {"n": "9", "mu": "0"},
    "N above the range": {"n": "2001", "mu": "0"},
    "N not a number": {"n": "many", "mu": "0"},
    "N fractional": {"n": "12.5", "mu": "0"},
    "N empty": {"n": "", "mu": "0"},
    "N negative": {"n": "-50", "mu": "0"},
    "N missing": {"mu": "0"},
    "N boolean": {"n": True, "mu": "0"},
    "N float": {"n": 50.0, "mu": "0"},
    "mu negative": {"n": "50", "mu": "-0.1"},
    "mu above the range": {"n": "50", "mu": "10.5"},
    "mu nan": {"n": "50", "mu": "nan"},
    "mu infinite": {"n": "50", "mu": "inf"},
    "mu text": {"n": "50", "mu": "sticky"},
    "mu missing": {"n": "50"},
    "unknown field": {"n": "50", "mu": "0", "seed": "3"},
    "not an object": ["n", "mu"],
}


@pytest.mark.parametrize("form", BAD_FORMS.values(), ids=BAD_FORMS.keys())
def test_bad_requests_are_refused_with_one_sentence(form):
    with pytest.raises(InputError) as err:
        lab_request(form)
    text = str(err.value)
    assert "\n" not in text and text.endswith(".") and len(text) < 200


def _post(url: str, body: bytes, kind: str = "application/json") -> tuple[int, dict]:
    req = urllib.request.Request(url + "api/compress", data=body, headers={"Content-Type": kind})
    try:
        with urllib.request.urlopen(req, timeout=30) as r:
            return r.status, json.loads(r.read())
    except urllib.error.HTTPError as err:
        return err.code, json.loads(err.read())


def _get(url: str) -> tuple[int, dict]:
    try:
        with urllib.request.urlopen(url, timeout=30) as r:
            return r.status, json.loads(r.read())
    except urllib.error.HTTPError as err:
        return err.code, json.loads(err.read())


def _wait(url: str, job: int, timeout: float = 60.0) -> dict:
    t = time.monotonic()
    while time.monotonic() - t < timeout:
        status, body = _get(f"{url}api/states?job={job}&since=0")
        assert status == 200, body
        if not body["running"]:
            return body
        time.sleep(0.1)
    raise AssertionError("the lab's compression did not finish")


@pytest.fixture
def lab():
    with start_lab(schedule=QUICK) as server:
        yield server


def test_the_lab_binds_this_machine_only_by_default(lab):
    # Defect: binding "" or 0.0.0.0 (every interface) by default.
    assert lab.httpd.server_address[0] == "127.0.0.1" and lab.url.startswith("http://127.0.0.1:")
    with urllib.request.urlopen(lab.url, timeout=30) as r:
        page = r.read().decode()
        assert r.headers["Content-Type"].startswith("text/html")
    assert 'id="lab-form"' in page and "http:" not in page.replace(lab.url, "")


def test_compress_produces_the_schedules_states(lab):
    # Defects: states lost between the thread and the endpoint, the schedule not followed, a state
    # delivered twice when polling from an offset.
    status, body = _post(lab.url, b'{"n": "30", "mu": "0.5"}')
    assert status == 200, body
    done = _wait(lab.url, body["job"])
    rho = np.array([s["rho_v"] for s in done["states"]])
    want = np.append(np.arange(QUICK.rho_start, QUICK.rho_end - 1e-9, QUICK.d_rho), QUICK.rho_end)
    assert done["error"] is None and rho == pytest.approx(want, abs=1e-12)
    assert [s["index"] for s in done["states"]] == list(range(len(want)))
    last = done["states"][-1]
    assert last["p_star"] > 0 and last["z"] > 0 and last["frame"]["lines"]  # jammed at rho_V = 0.90
    assert len(last["frame"]["x"]) == 30
    _, tail = _get(f"{lab.url}api/states?job={body['job']}&since=2")
    assert [s["index"] for s in tail["states"]] == list(range(2, len(want)))


def test_form_encoded_requests_work_too(lab):
    status, body = _post(lab.url, b"n=20&mu=0", "application/x-www-form-urlencoded")
    assert status == 200, body
    assert len(_wait(lab.url, body["job"])["states"]) >= 3


def test_bad_values_get_400_with_the_sentence(lab):
    # Defect: a bad form crashing the handler (HTTP 500, or an HTML traceback) instead of a JSON error.
    for body, needle in ((b'{"n": "5", "mu": "0"}', "from 10 to 2000"), (b'{"n": "50", "mu": "-1"}', "from 0 to 10"),
                         (b"{not json", "not JSON"), (b'"text"', "JSON object")):
        status, answer = _post(lab.url, body)
        assert status == 400 and needle in answer["error"], (body, answer)
    status, answer = _post(lab.url, b"x" * 5000)
    assert status == 400 and "at most" in answer["error"]


def test_a_second_compress_while_one_runs_is_409(tmp_path):
    slow = LabSchedule(rho_start=0.72, rho_end=0.90, d_rho=0.002, kernel="numpy")  # ~90 states
    with start_lab(schedule=slow) as server:
        status, first = _post(server.url, b'{"n": "200", "mu": "0"}')
        assert status == 200
        status, second = _post(server.url, b'{"n": "20", "mu": "0"}')
        assert status == 409 and "wait" in second["error"]
    # close() stopped the compression after its current state, long before the schedule's 91 states
    after = server.lab.poll(first["job"])
    assert not after["running"] and 1 <= after["n_states"] < 91


def test_unknown_paths_and_jobs_are_json_errors(lab):
    assert _get(lab.url + "nothing")[0] == 404
    assert _get(lab.url + "api/states?job=99&since=0")[0] == 404
    assert _get(lab.url + "api/states?job=x")[0] == 400
    assert _get(lab.url + "api/states?job=1&since=-3")[0] == 400


def test_a_port_in_use_is_one_line_and_exit_2(capsys):
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        s.listen()
        code = main(["lab", "--port", str(s.getsockname()[1])])
    err = capsys.readouterr().err
    assert code == 2 and err.startswith("jamkit: error: cannot serve the lab") and err.count("\n") == 1


def test_the_lab_command_serves_until_ctrl_c(monkeypatch, capsys):
    """In-process: the command's wait is interrupted, as Ctrl-C would, once the page has been fetched."""
    fetched = []

    def interrupt(seconds):
        url = capsys.readouterr().out.split()[3]
        with urllib.request.urlopen(url, timeout=30) as r:
            fetched.append(r.read())
        raise KeyboardInterrupt

    monkeypatch.setattr(time, "sleep", interrupt)
    assert main(["lab", "--kernel", "numpy"]) == 0
    assert b'id="compress"' in fetched[0] and "stopped" in capsys.readouterr().out


def test_listening_beyond_this_machine_is_announced(monkeypatch, capsys):
    # Defect: --host 0.0.0.0 opening the lab to the network without a word.
    def interrupt(seconds):
        raise KeyboardInterrupt

    monkeypatch.setattr(time, "sleep", interrupt)
    assert main(["lab", "--host", "0.0.0.0", "--kernel", "numpy"]) == 0
    err = capsys.readouterr().err
    assert "warning" in err and "anyone who can reach this machine" in err


def test_ctrl_c_stops_the_lab_whichever_thread_the_signal_lands_on(capsys, monkeypatch, python_sigint):
    """Linux may hand a process's SIGINT to any thread that does not block it; Python's handler then only
    sets a flag, which the main thread reads when it next runs Python code. Here the signal is sent to a
    helper thread, not to the main one: the lab must stop within its 0.5 s sleep, not when a watchdog's
    second signal straight to the main thread (6 s later) wakes it. Planted: the lab's one-hour sleep back
    (a CI run hung in the subprocess test below); the lab then stops only at the watchdog and this fails."""
    main_thread, done, give_up, sent = threading.get_ident(), threading.Event(), threading.Event(), []
    real_sleep = time.sleep

    def sleep(seconds):  # the lab's sleep, which the watchdog can always end
        if give_up.is_set():
            raise KeyboardInterrupt
        real_sleep(seconds)

    def poke():
        real_sleep(1.5)  # the lab is listening well before
        sent.append(time.monotonic())
        signal.pthread_kill(threading.get_ident(), signal.SIGINT)  # into this thread, not the main one
        if not done.wait(6.0):  # the watchdog: never leave the test hanging
            give_up.set()
            signal.pthread_kill(main_thread, signal.SIGINT)

    monkeypatch.setattr(time, "sleep", sleep)

    helper = threading.Thread(target=poke, daemon=True)
    helper.start()
    assert main(["lab", "--kernel", "numpy"]) == 0
    stopped = time.monotonic()
    done.set()
    helper.join()
    assert "stopped" in capsys.readouterr().out
    assert stopped - sent[0] < 3.0, f"the lab stopped {stopped - sent[0]:.1f} s after Ctrl-C"


@pytest.mark.slow  # a fresh interpreter importing jamkit: ~5 s on the shared machine
def test_jamkit_lab_prints_its_url_serves_and_stops_on_ctrl_c(python_sigint):
    # python_sigint: a child inherits an ignored SIGINT, and Python then leaves it ignored.
    env = dict(os.environ, PYTHONPATH=str(ROOT), MPLBACKEND="Agg")
    proc = subprocess.Popen([sys.executable, "-m", "jamkit", "lab", "--kernel", "numpy"], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, env=env, cwd=ROOT)
    try:
        line = proc.stdout.readline()
        assert line.startswith("jamkit lab: open http://127.0.0.1:"), line + proc.stderr.read()
        url = line.split()[3]
        with urllib.request.urlopen(url, timeout=30) as r:
            assert b"compress" in r.read()
        proc.send_signal(signal.SIGINT)
        out, err = proc.communicate(timeout=30)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 0 and "stopped" in out and "Traceback" not in err, err
