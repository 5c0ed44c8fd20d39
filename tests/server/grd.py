"""Test harness for granaryd: start a real daemon on 127.0.0.1 port 0 with a
temporary data directory and a port file, talk HTTP to it (standard library
only), and stop it with SIGTERM requiring a clean exit."""
import json
import os
import re
import shutil
import signal
import subprocess
import sys
import tempfile
import time
import urllib.error
import urllib.request

GRANARYD = os.environ.get("GRANARYD", "granaryd")
FAILURES = []


def check(cond, what):
    """Records a failed check without stopping the test."""
    print(("ok   " if cond else "FAIL ") + what, flush=True)
    if not cond:
        FAILURES.append(what)
    return cond


def finish():
    print(f"{len(FAILURES)} failed checks" if FAILURES else "all checks passed")
    sys.exit(1 if FAILURES else 0)


class Response:
    def __init__(self, status, headers, body):
        self.status = status
        self.headers = headers
        self.body = body

    def json(self):
        return json.loads(self.body)


class Daemon:
    def __init__(self, *args, data_dir=None, env=None):
        self.own_dir = data_dir is None
        self.dir = data_dir or tempfile.mkdtemp(prefix="granaryd-test-")
        self.args = list(args)
        self.env = dict(os.environ, **(env or {}))
        self.proc = None
        self.port = None

    def start(self, timeout=20):
        port_file = os.path.join(self.dir, "port")
        if os.path.exists(port_file):
            os.unlink(port_file)
        self.log = open(os.path.join(self.dir, "daemon.log"), "ab")
        cmd = [GRANARYD, "--listen", "127.0.0.1:0", "--port-file", port_file,
               "--data-dir", os.path.join(self.dir, "var")] + self.args
        self.proc = subprocess.Popen(cmd, stdout=self.log, stderr=self.log, env=self.env)
        t0 = time.time()
        while not os.path.exists(port_file):
            if self.proc.poll() is not None:
                raise RuntimeError(f"granaryd exited with {self.proc.returncode}: "
                                   + self.log_text())
            if time.time() - t0 > timeout:
                raise RuntimeError("granaryd did not write its port file")
            time.sleep(0.05)
        self.port = int(open(port_file).read())
        self.url = f"http://127.0.0.1:{self.port}"
        return self

    def log_text(self):
        try:
            return open(os.path.join(self.dir, "daemon.log"), errors="replace").read()
        except OSError:
            return ""

    def stop(self, timeout=60):
        """SIGTERM; returns the exit code (None when it had to be killed)."""
        if not self.proc:
            return 0
        self.proc.send_signal(signal.SIGTERM)
        try:
            rc = self.proc.wait(timeout)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            self.proc.wait()
            rc = None
        self.proc = None
        self.log.close()
        return rc

    def kill9(self):
        self.proc.send_signal(signal.SIGKILL)
        self.proc.wait()
        self.proc = None
        self.log.close()

    def cleanup(self):
        if self.proc:
            self.proc.kill()
            self.proc.wait()
        if self.own_dir and not os.environ.get("KEEP_TEST_DIRS"):
            shutil.rmtree(self.dir, ignore_errors=True)

    def request(self, method, path, body=None, headers=None, raw=None, timeout=30):
        data = raw if raw is not None else (json.dumps(body).encode() if body is not None
                                            else None)
        h = {"Content-Type": "application/json"} if data is not None else {}
        h.update(headers or {})
        req = urllib.request.Request(self.url + path, data=data, method=method, headers=h)
        try:
            with urllib.request.urlopen(req, timeout=timeout) as r:
                return Response(r.status, r.headers, r.read())
        except urllib.error.HTTPError as e:
            return Response(e.code, e.headers, e.read())

    def get(self, path, **kw):
        return self.request("GET", path, **kw)

    def submit(self, scene, process="silo-discharge", **inputs):
        inputs = dict(inputs, scene=scene)
        return self.request("POST", f"/processes/{process}/execution", {"inputs": inputs})

    def job_dir(self, job_id):
        return os.path.join(self.dir, "var", "jobs", job_id)

    def wait(self, job_id, statuses=("successful", "failed", "dismissed"), timeout=120):
        t0 = time.time()
        while time.time() - t0 < timeout:
            r = self.get(f"/jobs/{job_id}")
            if r.status == 200 and r.json()["status"] in statuses:
                return r.json()
            time.sleep(0.2)
        raise RuntimeError(f"job {job_id} did not reach {statuses} in {timeout} s")


def alive(pid):
    """Whether process pid runs (not a zombie)."""
    try:
        with open(f"/proc/{pid}/stat") as f:
            return f.read().rsplit(")", 1)[1].split()[0] not in ("Z", "X")
    except (OSError, IndexError):
        return False


def kill_sessions(sids):
    """SIGKILL to every process of those sessions (a run: mpirun puts each rank
    in a process group of its own, in mpirun's session)."""
    for pid in os.listdir("/proc"):
        try:
            with open(f"/proc/{pid}/stat") as f:
                if int(f.read().rsplit(")", 1)[1].split()[3]) in sids:
                    os.kill(int(pid), signal.SIGKILL)
        except (OSError, ValueError, IndexError):
            pass


def kill_runs(d):
    """Kills what is left of every process run the daemon launched (their
    sessions, from the handles its log names)."""
    kill_sessions({int(x) for x in re.findall(r"process run local:(\d+):", d.log_text())})


def fake_engine(path, rank_var, ntasks_var=None):
    """Writes an executable stand-in for `granary run` on every rank: it writes
    rankR.txt (its pid, OMP_NUM_THREADS, the task count when ntasks_var names
    its variable, its arguments), rank 0 a status file of a running job at step
    4321, then it waits."""
    tasks = " ${%s:-?}" % ntasks_var if ntasks_var else ""
    with open(path, "w") as f:
        f.write(f"""#!/bin/sh
# A stand-in for `granary run` on every rank: says where it runs, reports a step, waits.
rank=${{{rank_var}:-0}}
echo "$$ $OMP_NUM_THREADS{tasks} $*" > "rank$rank.txt"
if [ "$rank" = 0 ]; then
  printf '{{"format":"granary-status","version":1,"state":"running","pid":%d,"stage":"discharge",' $$ > status.json.tmp
  printf '"stage_index":2,"nstages":3,"step":4321,"sim_time":0.02,"grains":150,"grains_in_silo":150,' >> status.json.tmp
  printf '"particle_steps_per_s":1000,"eta_s":5,"progress":40,"checkpoint_step":-1}}' >> status.json.tmp
  mv status.json.tmp status.json
fi
exec sleep 300
""")
    os.chmod(path, 0o700)


def read_ranks(job_dir, ranks=2, timeout=60):
    """The words of each rank's rankR.txt (fake_engine), waiting up to timeout
    for all of them; [] for a rank that wrote none."""
    t0 = time.time()
    paths = [os.path.join(job_dir, f"rank{r}.txt") for r in range(ranks)]
    while time.time() - t0 < timeout and not all(os.path.exists(p) for p in paths):
        time.sleep(0.1)
    out = []
    for p in paths:
        try:
            with open(p) as f:
                out.append(f.read().split())
        except OSError:
            out.append([])
    return out


def h5_values(path, dataset):
    """A dataset's values as floats, read with h5dump."""
    out = subprocess.run(["h5dump", "-m", "%.17g", "-d", dataset, "-y", "-w", "0", path],
                         capture_output=True, text=True, check=True,
                         env=dict(os.environ, HDF5_USE_FILE_LOCKING="FALSE")).stdout
    start = out.index("DATA {") + len("DATA {")
    body = out[start:out.index("}", start)]
    return [float(x) for x in body.replace("\n", " ").replace(",", " ").split()
            if x.strip() and not x.startswith("(")]


def h5_attr(path, obj, name):
    out = subprocess.run(["h5dump", "-m", "%.17g", "-a", f"{obj}/{name}", "-y", "-w", "0", path],
                         capture_output=True, text=True, check=True,
                         env=dict(os.environ, HDF5_USE_FILE_LOCKING="FALSE")).stdout
    start = out.index("DATA {") + len("DATA {")
    body = out[start:out.index("}", start)].strip()
    return body.strip('"') if body.startswith('"') else float(body.split()[0])


def h5_differences(a, b, skip_attrs=()):
    """Every difference between two HDF5 files, read with h5py: the objects
    present, each dataset's type, shape and values (NaN equal to NaN, floats
    compared bit for bit otherwise) and every attribute of every object.
    skip_attrs holds "object@name" pairs left out of the comparison. Returns
    (differences, counts) with counts of datasets and attributes compared."""
    import h5py  # Debian's python3-h5py

    import numpy as np

    def same(x, y):
        x, y = np.asarray(x), np.asarray(y)
        if x.shape != y.shape or x.dtype != y.dtype:
            return False
        if x.dtype.kind in "OU":  # variable-length strings
            return bool(np.array_equal(x, y))
        return x.tobytes() == y.tobytes()  # bit for bit, NaN included

    diffs, counts = [], {"datasets": 0, "attributes": 0, "groups": 0}
    env = os.environ.get("HDF5_USE_FILE_LOCKING")
    os.environ["HDF5_USE_FILE_LOCKING"] = "FALSE"
    try:
        with h5py.File(a, "r") as fa, h5py.File(b, "r") as fb:
            def names(g, prefix="", out=None):
                # every link, hard links included (h5py's visit sees an object once)
                out = ["/"] if out is None else out
                for k in g.keys():
                    out.append(f"{prefix}/{k}")
                    if isinstance(g[k], h5py.Group):
                        names(g[k], f"{prefix}/{k}", out)
                return out
            na, nb = names(fa), names(fb)
            for n in sorted(set(na) ^ set(nb)):
                diffs.append(f"{n}: only in {'the first' if n in na else 'the second'} file")
            for n in sorted(set(na) & set(nb)):
                oa, ob = fa[n], fb[n]
                if isinstance(oa, h5py.Dataset) != isinstance(ob, h5py.Dataset):
                    diffs.append(f"{n}: a dataset in one file, a group in the other")
                    continue
                if isinstance(oa, h5py.Dataset):
                    counts["datasets"] += 1
                    if oa.dtype != ob.dtype or oa.shape != ob.shape:
                        diffs.append(f"{n}: {oa.dtype}{oa.shape} against {ob.dtype}{ob.shape}")
                    elif not same(oa[()], ob[()]):
                        diffs.append(f"{n}: values differ")
                else:
                    counts["groups"] += 1
                ka, kb = set(oa.attrs.keys()), set(ob.attrs.keys())
                for k in sorted(ka ^ kb):
                    if f"{n}@{k}" not in skip_attrs:
                        diffs.append(f"{n}@{k}: only in {'the first' if k in ka else 'the second'}")
                for k in sorted(ka & kb):
                    if f"{n}@{k}" in skip_attrs:
                        continue
                    counts["attributes"] += 1
                    if not same(oa.attrs[k], ob.attrs[k]):
                        diffs.append(f"{n}@{k}: {oa.attrs[k]!r} against {ob.attrs[k]!r}")
    finally:
        if env is None:
            del os.environ["HDF5_USE_FILE_LOCKING"]
        else:
            os.environ["HDF5_USE_FILE_LOCKING"] = env
    return diffs, counts
