"""The lab: a local page where a class sets N and μ, presses *compress* and watches the packing jam.

:func:`start_lab` serves the page from this machine with the standard library (``http.server`` in a
thread, bound to 127.0.0.1 unless told otherwise). Pressing *compress* posts N and μ to
``api/compress``; the server checks them (:func:`lab_request`: N from :data:`LAB_N_RANGE`, μ from
:data:`LAB_MU_RANGE`) and runs a small compression in a background thread (:class:`LabSchedule`: a
random loose start squeezed to ρ_V = 0.72, then :func:`jamkit.protocols.compress` to 0.90 in steps of
0.015: 0.5 s of CPU at N = 50, 2-4 s at N = 2000); the page polls ``api/states`` and draws each
new state on a canvas with its ρ_V, Z and P*, and the P*(ρ_V) and Z(ρ_V) curves so far. Bad values
come back as HTTP 400 with a JSON ``{"error": sentence}`` that the page shows; nothing a class types
reaches the page as a traceback.

Endpoints (all answers JSON except the page):

* ``GET /`` — the page (self-contained, as :mod:`jamkit.view`'s);
* ``POST /api/compress`` with ``{"n": N, "mu": MU}`` (JSON or form-encoded) — ``{"job": id}``;
  400 on bad values, 409 while another compression runs;
* ``GET /api/states?job=ID&since=K`` — ``{"job", "running", "error", "n_states", "states"}``: the
  states from the K-th on, each ``{"index", "rho_v", "z", "p_star", "text", "flag", "frame",
  "limits"}`` (:func:`jamkit.view.frame_data`, :func:`jamkit.view.state_text`).

Units as everywhere: lengths in d_S, forces in K_n d_S, P* = P / K_n. The force lines of every lab
picture use one fixed reference force, :data:`LAB_FORCE_SCALE`, so pictures of two runs (two μ) are
comparable line for line.
"""

from __future__ import annotations

import itertools
import json
import math
import sys
import threading
import traceback
from dataclasses import dataclass, field
from http import HTTPStatus
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer
from typing import Mapping
from urllib.parse import parse_qs, urlsplit

from .errors import InputError, JamkitError
from .protocols import compress, squeeze_to
from .scenarios import loose
from .view import COLOURS, PACKING_SCRIPT, PAGE_STYLE, frame_data, state_text

__all__ = ["LAB_FORCE_SCALE", "LAB_MU_RANGE", "LAB_N_RANGE", "Lab", "LabBusy", "LabRequest", "LabSchedule",
           "LabServer", "lab_html", "lab_request", "lab_state", "start_lab"]

#: Disk counts a lab run accepts: at least a small cluster, at most what a classroom machine compresses
#: in seconds (measured, the whole default schedule, numba kernel: N = 2000 takes 2 s of CPU at
#: μ = 0 or 0.5 and 4 s at μ = 10; N = 50 takes 0.5 s).
LAB_N_RANGE = (10, 2000)
#: Friction coefficients a lab run accepts: frictionless to far beyond any real grain (the paper's
#: largest μ is 10).
LAB_MU_RANGE = (0.0, 10.0)
#: Reference force of every lab picture, K_n d_S (drawn FORCE_REF_WIDTH wide). Why this value: at the
#: schedule's last density, ρ_V = 0.90, the largest contact force is about 0.1 K_n d_S at μ = 0 and
#: above 0.14 (the width cap, 1.4x) with friction (measured at N = 50 and 2000, μ = 0, 0.5, 10): the
#: strongest lines of the densest states reach the cap, the weak ones stay visible.
LAB_FORCE_SCALE = 0.1
#: Largest request body the server reads, bytes (a form of two numbers is a few dozen).
MAX_BODY_BYTES = 4096


@dataclass(frozen=True)
class LabSchedule:
    """The compression a lab run performs (densities ρ_V, dimensionless): a random loose start with
    ``seed``, squeezed affinely to ``rho_start``, then compressed to ``rho_end`` in steps of ``d_rho``
    (each state relaxed), with the force ``kernel`` (None: numba when installed)."""

    rho_start: float = 0.72
    rho_end: float = 0.90
    d_rho: float = 0.015
    seed: int = 1
    kernel: str | None = None


@dataclass(frozen=True)
class LabRequest:
    """What a class asks for: ``n`` disks with friction coefficient ``mu``."""

    n: int
    mu: float


def _one_line(value) -> str:
    text = repr(value) if not isinstance(value, str) else repr(value.strip())
    return text if len(text) <= 40 else text[:37] + "...'"


def lab_request(form: Mapping[str, object]) -> LabRequest:
    """Check a compress request (the form's ``n`` and ``mu``, text or numbers) and return it; raise
    :class:`~jamkit.errors.InputError` with one sentence the page shows otherwise.

    >>> lab_request({"n": "200", "mu": "0.5"})
    LabRequest(n=200, mu=0.5)
    >>> lab_request({"n": "5", "mu": "0"})
    Traceback (most recent call last):
    ...
    jamkit.errors.InputError: N must be a whole number of disks from 10 to 2000, got '5'.
    """
    if not isinstance(form, Mapping):
        raise InputError("the request must be a JSON object with the fields n and mu.")
    lo, hi = LAB_N_RANGE
    raw_n = form.get("n")
    n = None
    if isinstance(raw_n, int) and not isinstance(raw_n, bool):
        n = raw_n
    elif isinstance(raw_n, str) and raw_n.strip().lstrip("+").isdigit():
        n = int(raw_n.strip())
    if n is None or not lo <= n <= hi:
        raise InputError(f"N must be a whole number of disks from {lo} to {hi}, got {_one_line(raw_n)}.")
    mlo, mhi = LAB_MU_RANGE
    raw_mu = form.get("mu")
    mu = None
    if isinstance(raw_mu, (int, float)) and not isinstance(raw_mu, bool):
        mu = float(raw_mu)
    elif isinstance(raw_mu, str):
        try:
            mu = float(raw_mu.strip())
        except ValueError:
            mu = None
    if mu is None or not math.isfinite(mu) or not mlo <= mu <= mhi:
        raise InputError(f"the friction coefficient mu must be a number from {mlo:g} to {mhi:g}, "
                         f"got {_one_line(raw_mu)}.")
    unknown = sorted(set(form) - {"n", "mu"})
    if unknown:
        raise InputError(f"unknown field(s) {', '.join(map(repr, unknown))}; the lab takes n and mu only.")
    return LabRequest(n, mu)


def lab_state(st) -> dict:
    """A :class:`~jamkit.protocols.CompressionState` as the page receives it (JSON-ready)."""
    m, p = st.measures, st.packing
    cell = p.boundary.cell()
    return {"index": int(st.index), "rho_v": float(m["rho_v"]), "z": float(m["z"]), "p_star": float(m["p_star"]),
            "text": state_text(m["rho_v"], None, m["z"], m["p_star"]), "flag": st.flag,
            "frame": frame_data(p, LAB_FORCE_SCALE), "limits": [float(cell.lo), float(cell.hi)]}


@dataclass
class _Job:
    id: int
    request: LabRequest
    states: list = field(default_factory=list)
    error: str | None = None
    running: bool = True
    cancel: threading.Event = field(default_factory=threading.Event)
    thread: threading.Thread | None = None


class LabBusy(InputError):
    """A compress request while another compression runs (HTTP 409)."""


class Lab:
    """The lab's state: at most one compression at a time, its states as they arrive. Thread-safe;
    :meth:`start` and :meth:`poll` are what the HTTP endpoints call."""

    def __init__(self, schedule: LabSchedule | None = None):
        self.schedule = LabSchedule() if schedule is None else schedule
        self._lock = threading.Lock()
        self._ids = itertools.count(1)
        self._job: _Job | None = None

    def start(self, request: LabRequest) -> int:
        """Start a compression for ``request`` in a background thread; return its job id. Raises
        :class:`LabBusy` while another one runs."""
        with self._lock:
            if self._job is not None and self._job.running:
                r = self._job.request
                raise LabBusy(f"a compression is running (N = {r.n}, mu = {r.mu:g}); wait until it has finished.")
            job = _Job(next(self._ids), request)
            job.thread = threading.Thread(target=self._run, args=(job,), name=f"jamkit-lab-{job.id}", daemon=True)
            self._job = job
        job.thread.start()
        return job.id

    def _run(self, job: _Job) -> None:
        s = self.schedule
        try:
            p = squeeze_to(loose(job.request.n, s.seed, mu=job.request.mu), s.rho_start)
            for st in compress(p, s.rho_end, s.d_rho, kernel=s.kernel):
                state = lab_state(st)
                with self._lock:
                    job.states.append(state)
                if job.cancel.is_set():
                    break
        except JamkitError as exc:
            job.error = str(exc)
        except Exception:  # a bug: its traceback goes to the server's terminal, a sentence to the page
            traceback.print_exc(file=sys.stderr)
            job.error = "the compression failed inside jamkit (a bug; the traceback is in the lab's terminal)."
        finally:
            with self._lock:
                job.running = False

    def poll(self, job_id: int, since: int = 0) -> dict:
        """The job's states from the ``since``-th on, and whether it still runs (see the module docstring)."""
        with self._lock:
            job = self._job
            if job is None or job.id != job_id:
                raise InputError(f"no compression {job_id} on this lab; press compress to start one.")
            return {"job": job.id, "running": job.running, "error": job.error, "n_states": len(job.states),
                    "states": job.states[since:]}

    def close(self, timeout: float = 30.0) -> None:
        """Ask a running compression to stop after its current state, and wait for it."""
        job = self._job
        if job is not None and job.thread is not None:
            job.cancel.set()
            job.thread.join(timeout)


_PAGE = """<!DOCTYPE html>
<html lang="en">
<head>
<meta charset="utf-8">
<title>jamkit lab</title>
<link rel="icon" href="data:,">
<style>
{style}
</style>
</head>
<body>
<h1>jamkit lab: compress soft disks until they jam</h1>
<form id="lab-form" novalidate>
  <label>N (disks, {n_lo} to {n_hi}) <input id="n" name="n" type="text" inputmode="numeric" value="200"
    size="6"></label>
  <label>μ (friction, {mu_lo:g} to {mu_hi:g}) <input id="mu" name="mu" type="text" inputmode="decimal" value="0"
    size="6"></label>
  <button id="compress" type="submit">compress</button>
  <span id="status"></span>
</form>
<p id="message" class="error" role="alert"></p>
<div class="numbers">
  state <span class="value" id="state-index">–</span>
  ρ<sub>V</sub> = <span class="value" id="rho_v">–</span>
  Z = <span class="value" id="z">–</span>
  P* = <span class="value" id="p_star">–</span>
</div>
<div class="row">
  <div>
    <canvas id="packing" width="640" height="690"></canvas>
    <div class="legend">
      <span class="swatch" style="background:{c[small]}"></span>small
      <span class="swatch" style="background:{c[big]}"></span>big
      <span class="swatch rattler" style="background:{c[small_rattler]}"></span><span
        class="swatch rattler" style="background:{c[big_rattler]}"></span>rattlers (pale, dashed)
      <br><span class="bar" style="background:{c[force]}"></span>normal force, width ∝ |f|; the bar below the
      packing is |f| = {force:g} K<sub>n</sub> d<sub>S</sub> in every lab picture
    </div>
  </div>
  <div>
    <canvas id="curve-p" width="420" height="250"></canvas><br>
    <canvas id="curve-z" width="420" height="250"></canvas>
    <table id="states-table">
      <thead><tr><th>state</th><th>ρ<sub>V</sub></th><th>Z</th><th>P*</th></tr></thead>
      <tbody></tbody>
    </table>
  </div>
</div>
<p class="legend">ρ<sub>V</sub>: disk area over container area; Z: contacts per disk; P* = P / K<sub>n</sub>,
the wall pressure over the contact stiffness. The container shrinks from ρ<sub>V</sub> = {rho_start:g} to
{rho_end:g} in steps of {d_rho:g}; each state is relaxed to rest.</p>
<script>
{packing_script}
{lab_script}
</script>
</body>
</html>
"""

_LAB_SCRIPT = r"""
(function () {
  var colours = COLOURS_JSON;
  var style = {colours: colours, ref_width: REF_WIDTH, force_scale: FORCE_SCALE};
  var form = document.getElementById("lab-form"), button = document.getElementById("compress");
  var message = document.getElementById("message"), status = document.getElementById("status");
  var body = document.querySelector("#states-table tbody"), canvas = document.getElementById("packing");
  var curveP = document.getElementById("curve-p"), curveZ = document.getElementById("curve-z");
  var job = null, count = 0, limits = null, curve = {x: [], p: [], z: []};
  function say(text) { message.textContent = text; }
  function answer(r) {
    return r.json().then(function (b) { return {ok: r.ok, body: b}; },
                         function () { return {ok: false, body: {error: "the lab answered " + r.status + "."}}; });
  }
  function show(st) {
    ["rho_v", "z", "p_star"].forEach(function (k) { document.getElementById(k).textContent = st.text[k]; });
    document.getElementById("state-index").textContent = String(st.index);
    if (limits === null) { limits = st.limits; }
    drawPacking(canvas, st.frame, limits, style);
    curve.x.push(st.rho_v); curve.p.push(st.p_star); curve.z.push(st.z);
    drawCurve(curveP, curve.x, curve.p, st.rho_v, st.p_star, "ρ_V", "P* = P / K_n", colours);
    drawCurve(curveZ, curve.x, curve.z, st.rho_v, st.z, "ρ_V", "Z", colours);
    var row = document.createElement("tr");
    [String(st.index), st.text.rho_v, st.text.z, st.text.p_star].forEach(function (t) {
      var td = document.createElement("td"); td.textContent = t; row.appendChild(td);
    });
    body.appendChild(row);
    if (st.flag) { say("state " + st.index + ": " + st.flag); }
  }
  function poll() {
    fetch("api/states?job=" + job + "&since=" + count, {cache: "no-store"}).then(answer).then(function (res) {
      if (!res.ok) { say(res.body.error); button.disabled = false; return; }
      res.body.states.forEach(show);
      count += res.body.states.length;
      if (res.body.running) {
        status.textContent = "compressing: " + count + " states";
        setTimeout(poll, 250);
      } else {
        status.textContent = "done: " + count + " states";
        if (res.body.error) { say(res.body.error); }
        button.disabled = false;
      }
    }).catch(function (e) { say("the lab server does not answer (" + e + "); is jamkit lab still running?");
                            button.disabled = false; });
  }
  form.addEventListener("submit", function (ev) {
    ev.preventDefault();
    say("");
    button.disabled = true;
    var request = {n: document.getElementById("n").value, mu: document.getElementById("mu").value};
    fetch("api/compress", {method: "POST", headers: {"Content-Type": "application/json"},
                           body: JSON.stringify(request)}).then(answer).then(function (res) {
      if (!res.ok) { say(res.body.error); button.disabled = false; return; }
      job = res.body.job; count = 0; limits = null; curve = {x: [], p: [], z: []};
      while (body.firstChild) { body.removeChild(body.firstChild); }
      status.textContent = "compressing";
      poll();
    }).catch(function (e) { say("the lab server does not answer (" + e + "); is jamkit lab still running?");
                            button.disabled = false; });
  });
})();
"""


def lab_html(schedule: LabSchedule | None = None) -> str:
    """The lab page (self-contained HTML; it talks to the server that sent it through ``api/``).

    >>> page = lab_html()
    >>> 'id="compress"' in page, "http://" in page
    (True, False)
    """
    from .plot import FORCE_REF_WIDTH  # matplotlib: imported when the page is built, not with the command line

    s = LabSchedule() if schedule is None else schedule
    script = (_LAB_SCRIPT.replace("COLOURS_JSON", json.dumps(COLOURS)).replace("REF_WIDTH", repr(FORCE_REF_WIDTH))
              .replace("FORCE_SCALE", repr(LAB_FORCE_SCALE)))
    return _PAGE.format(style=PAGE_STYLE, n_lo=LAB_N_RANGE[0], n_hi=LAB_N_RANGE[1], mu_lo=LAB_MU_RANGE[0],
                        mu_hi=LAB_MU_RANGE[1], c=COLOURS, force=LAB_FORCE_SCALE, rho_start=s.rho_start,
                        rho_end=s.rho_end, d_rho=s.d_rho, packing_script=PACKING_SCRIPT, lab_script=script)


def _handler(lab: Lab, page: bytes) -> type[BaseHTTPRequestHandler]:
    """The request handler class of a lab: GET / (the page), GET api/states, POST api/compress."""
    class Handler(BaseHTTPRequestHandler):
        """The lab's three routes; every error is JSON ``{"error": sentence}`` with its HTTP status."""

        server_version = "jamkit-lab"

        def log_message(self, format, *args):  # noqa: A002 - http.server's name; polling would flood the terminal
            """Silent: the page polls several times a second, which would flood the terminal."""

        def _send(self, status: int, body: bytes, kind: str) -> None:
            self.send_response(status)
            self.send_header("Content-Type", kind)
            self.send_header("Content-Length", str(len(body)))
            self.send_header("Cache-Control", "no-store")
            self.end_headers()
            self.wfile.write(body)

        def _json(self, status: int, obj) -> None:
            self._send(status, json.dumps(obj, allow_nan=False).encode("utf-8"), "application/json; charset=utf-8")

        def do_GET(self):  # noqa: N802 - http.server's name
            """The page at /, and at api/states?job=ID&since=K the job's states from state K on."""
            url = urlsplit(self.path)
            if url.path in ("/", "/index.html"):
                return self._send(HTTPStatus.OK, page, "text/html; charset=utf-8")
            if url.path != "/api/states":
                return self._json(HTTPStatus.NOT_FOUND, {"error": f"no page {url.path!r} here; open / instead."})
            q = parse_qs(url.query)
            try:
                job = int(q.get("job", [""])[0])
                since = int(q.get("since", ["0"])[0])
                if since < 0:
                    raise ValueError
            except ValueError:
                return self._json(HTTPStatus.BAD_REQUEST, {"error": "api/states needs job=ID and since=K (integers)."})
            try:
                return self._json(HTTPStatus.OK, lab.poll(job, since))
            except InputError as exc:
                return self._json(HTTPStatus.NOT_FOUND, {"error": str(exc)})

        def do_POST(self):  # noqa: N802 - http.server's name
            """api/compress: start a compression of the form's (or JSON's) n and mu; answers its job ID."""
            if urlsplit(self.path).path != "/api/compress":
                return self._json(HTTPStatus.NOT_FOUND, {"error": "post to api/compress."})
            try:
                length = int(self.headers.get("Content-Length") or 0)
            except ValueError:
                length = -1
            if not 0 <= length <= MAX_BODY_BYTES:
                return self._json(HTTPStatus.BAD_REQUEST,
                                  {"error": f"a compress request is at most {MAX_BODY_BYTES} bytes of n and mu."})
            raw = self.rfile.read(length).decode("utf-8", errors="replace")
            try:
                if (self.headers.get("Content-Type") or "").startswith("application/x-www-form-urlencoded"):
                    form = {k: v[-1] for k, v in parse_qs(raw, keep_blank_values=True).items()}
                else:
                    try:
                        form = json.loads(raw or "{}")
                    except json.JSONDecodeError:
                        raise InputError("the request is not JSON; send {\"n\": N, \"mu\": MU}.") from None
                job = lab.start(lab_request(form))
            except LabBusy as exc:
                return self._json(HTTPStatus.CONFLICT, {"error": str(exc)})
            except InputError as exc:
                return self._json(HTTPStatus.BAD_REQUEST, {"error": str(exc)})
            return self._json(HTTPStatus.OK, {"job": job})

    return Handler


class LabServer:
    """A running lab: the HTTP server in a daemon thread. ``url`` is the page's address; :meth:`close`
    (or leaving a ``with`` block) stops the compression after its current state and the server."""

    def __init__(self, httpd: ThreadingHTTPServer, lab: Lab):
        self.httpd, self.lab = httpd, lab
        host, port = httpd.server_address[:2]
        self.host, self.port = host, port
        shown = f"[{host}]" if ":" in host else host
        self.url = f"http://{shown}:{port}/"
        self._thread = threading.Thread(target=httpd.serve_forever, name="jamkit-lab-server", daemon=True)
        self._thread.start()

    def close(self) -> None:
        """Stop the running compression after its current state, then the server and its thread."""
        self.lab.close()
        self.httpd.shutdown()
        self.httpd.server_close()
        self._thread.join(10.0)

    def __enter__(self) -> "LabServer":
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def start_lab(host: str = "127.0.0.1", port: int = 0, *, schedule: LabSchedule | None = None) -> LabServer:
    """Serve the lab on ``host``:``port`` (port 0: any free port) and return the running
    :class:`LabServer`; its ``url`` is the page. Raises :class:`~jamkit.errors.InputError` when the
    address cannot be bound (in use, not this machine's).

    >>> import json, urllib.request
    >>> with start_lab() as lab:
    ...     page = urllib.request.urlopen(lab.url).read().decode()
    ...     bad = urllib.request.Request(lab.url + "api/compress", data=b'{"n": "9", "mu": "0"}',
    ...                                  headers={"Content-Type": "application/json"})
    ...     try:
    ...         urllib.request.urlopen(bad)
    ...     except urllib.error.HTTPError as err:
    ...         answer = (err.code, json.loads(err.read())["error"])
    >>> lab.host, "compress" in page, answer
    ('127.0.0.1', True, (400, "N must be a whole number of disks from 10 to 2000, got '9'."))
    """
    if isinstance(port, bool) or not isinstance(port, int) or not 0 <= port <= 65535:
        raise InputError(f"the port must be an integer from 0 (any free port) to 65535, got {port!r}.")
    lab = Lab(schedule)
    try:
        httpd = ThreadingHTTPServer((host, port), _handler(lab, lab_html(lab.schedule).encode("utf-8")))
    except (OSError, OverflowError) as exc:
        reason = getattr(exc, "strerror", None) or str(exc)
        raise InputError(f"cannot serve the lab on {host}:{port} ({reason}); choose another --host or "
                         "--port.") from None
    httpd.daemon_threads = True
    return LabServer(httpd, lab)
