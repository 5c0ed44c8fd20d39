"""Tokens and owners: tokens must be non-empty and are read from the
environment or a file as well as argv (with a warning there); the Bearer
scheme in any case; several named tokens in a tokens file, each job owned by
the name that submitted it: another name neither lists, reads, reads the
results of nor dismisses it (404, as for a job that does not exist), an admin
does all of it. An older database gains the owner column when opened. Data
files are 0600 and folders 0700."""
import json
import os
import shutil
import sqlite3
import stat
import subprocess
import tempfile
import time

import grd
import scenes

tmp = tempfile.mkdtemp(prefix="granary-tokens-")


def as_(d, tok, method, path, body=None, scheme="Bearer"):
    return d.request(method, path, body=body, headers={"Authorization": f"{scheme} {tok}"})


def mode(path):
    return stat.S_IMODE(os.stat(path).st_mode)


# Refused tokens, before any socket is opened.
for args, env, what in ((["--token", "   "], {}, "a token of spaces"),
                        (["--token", ""], {}, "an empty token"),
                        (["--token", "a b"], {}, "a token with a space"),
                        ([], {"GRANARY_TOKEN": " \t"}, "GRANARY_TOKEN of white space")):
    p = subprocess.run([grd.GRANARYD, "--data-dir", os.path.join(tmp, "never")] + args,
                       capture_output=True, text=True, timeout=30,
                       env=dict(os.environ, **env))
    grd.check(p.returncode == 2 and "token" in p.stderr,
              f"{what} refused ({p.returncode}: {p.stderr.strip()})")
bad = os.path.join(tmp, "bad-tokens")
for text, what in (("alice\n", "a name without a token"), ("alice t1\nalice t2\n", "a name twice"),
                   ("al/ice t1\n", "a bad name"), ("alice t1 root\n", "an unknown role"),
                   ("# nothing\n", "no token at all")):
    open(bad, "w").write(text)
    p = subprocess.run([grd.GRANARYD, "--tokens-file", bad, "--data-dir",
                        os.path.join(tmp, "never")], capture_output=True, text=True, timeout=30)
    grd.check(p.returncode == 2 and "--tokens-file" in p.stderr,
              f"tokens file with {what} refused ({p.stderr.strip()})")

# The single token from the environment, from a file, and in argv (warned).
tf = os.path.join(tmp, "token")
open(tf, "w").write("from-a-file\n")
for args, env, tok in (([], {"GRANARY_TOKEN": "from-env"}, "from-env"),
                       (["--token-file", tf], {}, "from-a-file"),
                       (["--token", "in-argv"], {}, "in-argv")):
    d = grd.Daemon(*args, env=env).start()
    try:
        grd.check(as_(d, "nope", "GET", "/jobs").status == 401, f"{tok}: a wrong token is 401")
        for scheme in ("Bearer", "bearer", "BEARER"):
            st = as_(d, tok, "GET", "/jobs", scheme=scheme).status
            grd.check(st == 200, f"{tok}: '{scheme}' accepted ({st})")
    finally:
        grd.check(d.stop() == 0, "daemon exits 0")
        warned = "visible" in d.log_text()
        grd.check(warned == (tok == "in-argv"), f"{tok}: argv warning {warned}")
        d.cleanup()

# Several names.
tokens = os.path.join(tmp, "tokens")
open(tokens, "w").write("# name token [admin]\nalice tok-alice\nbob tok-bob\n\n"
                        "ops tok-ops admin\n")
os.chmod(tokens, 0o600)
d = grd.Daemon("--tokens-file", tokens, "--threads", "1").start()
try:
    r = as_(d, "tok-alice", "POST", "/processes/silo-discharge/execution",
            {"inputs": {"scene": scenes.lattice_silo(discharge_time=0.05)}})
    grd.check(r.status == 201, f"alice submits ({r.status})")
    job = r.json()["jobID"]
    r = as_(d, "tok-bob", "POST", "/processes/silo-discharge/execution",
            {"inputs": {"scene": scenes.lattice_silo(discharge_time=0.05)}})
    bobs = r.json()["jobID"]
    grd.check(as_(d, "tok-alice", "GET", f"/jobs/{job}").status == 200, "alice reads her job")
    grd.check(as_(d, "tok-bob", "GET", f"/jobs/{job}").status == 404, "bob cannot read it")
    grd.check(as_(d, "tok-bob", "GET", f"/jobs/{job}/results").status == 404,
              "nor its results")
    grd.check(as_(d, "tok-bob", "GET", f"/jobs/{job}/results/file").status == 404,
              "nor its file")
    grd.check(as_(d, "tok-bob", "DELETE", f"/jobs/{job}").status == 404, "nor dismiss it")
    ids = [j["jobID"] for j in as_(d, "tok-bob", "GET", "/jobs").json()["jobs"]]
    grd.check(ids == [bobs], f"bob's list holds his job only ({len(ids)})")
    lst = as_(d, "tok-ops", "GET", "/jobs").json()
    grd.check(lst["numberMatched"] == 2, f"the admin lists both ({lst['numberMatched']})")
    grd.check(as_(d, "tok-ops", "GET", f"/jobs/{job}").status == 200, "the admin reads it")
    for j in (job, bobs):
        t0 = time.time()
        while as_(d, "tok-ops", "GET", f"/jobs/{j}").json()["status"] not in (
                "successful", "failed"):
            time.sleep(0.2)
            if time.time() - t0 > 120:
                break
    grd.check(as_(d, "tok-ops", "DELETE", f"/jobs/{bobs}").status == 200,
              "the admin dismisses bob's job")
    var = os.path.join(d.dir, "var")
    jd = d.job_dir(job)
    files = [os.path.join(jd, f) for f in os.listdir(jd)]
    grd.check(mode(var) == 0o700 and mode(os.path.join(var, "jobs")) == 0o700 and
              mode(jd) == 0o700, f"folders 0700 ({oct(mode(var))}, {oct(mode(jd))})")
    grd.check(files and all(mode(f) == 0o600 for f in files) and
              mode(os.path.join(var, "granary.db")) == 0o600,
              f"files 0600 ({[(os.path.basename(f), oct(mode(f))) for f in files]})")
finally:
    grd.check(d.stop() == 0, "daemon exits 0")
    d.cleanup()

# An older database (no owner column, world-readable) is brought up to date.
old = tempfile.mkdtemp(prefix="granary-olddb-")
os.makedirs(os.path.join(old, "var", "jobs"))
os.chmod(os.path.join(old, "var"), 0o755)
db = sqlite3.connect(os.path.join(old, "var", "granary.db"))
db.executescript("""
CREATE TABLE meta(key TEXT PRIMARY KEY, value INTEGER NOT NULL);
CREATE TABLE jobs(seq INTEGER PRIMARY KEY AUTOINCREMENT, id TEXT NOT NULL UNIQUE,
 process TEXT NOT NULL, status TEXT NOT NULL CHECK(status IN
 ('accepted','running','successful','failed','dismissed')),
 priority INTEGER NOT NULL DEFAULT 0, created TEXT NOT NULL, started TEXT, finished TEXT,
 updated TEXT NOT NULL, message TEXT NOT NULL DEFAULT '', error TEXT NOT NULL DEFAULT '',
 scene TEXT NOT NULL, overweights TEXT, parent TEXT REFERENCES jobs(id) ON DELETE CASCADE,
 overweight REAL, checkpoint_step INTEGER NOT NULL DEFAULT -1, boot INTEGER NOT NULL DEFAULT 0,
 stage TEXT NOT NULL DEFAULT '', stage_index INTEGER NOT NULL DEFAULT 0,
 nstages INTEGER NOT NULL DEFAULT 0, step INTEGER NOT NULL DEFAULT 0,
 sim_time REAL NOT NULL DEFAULT 0, grains INTEGER NOT NULL DEFAULT 0,
 grains_in_silo INTEGER NOT NULL DEFAULT 0, psps REAL NOT NULL DEFAULT 0,
 eta_s REAL NOT NULL DEFAULT -1, progress REAL NOT NULL DEFAULT 0,
 version INTEGER NOT NULL DEFAULT 1);
INSERT INTO jobs(id, process, status, created, updated, scene, finished)
 VALUES('11111111-1111-4111-8111-111111111111', 'silo-discharge', 'failed',
        '2026-01-01T00:00:00.000Z', '2026-01-01T00:00:00.000Z', '{}',
        '2026-01-01T00:00:00.000Z');
""")
db.commit()
db.close()
d = grd.Daemon("--tokens-file", tokens, data_dir=old).start()
try:
    oldjob = "/jobs/11111111-1111-4111-8111-111111111111"
    grd.check(as_(d, "tok-ops", "GET", oldjob).status == 200,
              "the old database opens; the admin reads its job")
    grd.check(as_(d, "tok-alice", "GET", oldjob).status == 404,
              "a job from before the owners belongs to no name (admins only)")
    cols = [r[1] for r in sqlite3.connect(os.path.join(old, "var", "granary.db"))
            .execute("PRAGMA table_info(jobs)")]
    grd.check("owner" in cols, "the owner column was added")
    grd.check(mode(os.path.join(old, "var")) == 0o700, "the old data folder made 0700")
finally:
    grd.check(d.stop() == 0, "daemon exits 0")
    d.cleanup()
    shutil.rmtree(old, ignore_errors=True)
    shutil.rmtree(tmp, ignore_errors=True)
grd.finish()
