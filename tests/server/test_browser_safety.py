"""Browser safety: a web page must not drive the daemon. State-changing
requests need Content-Type application/json (415), every request a Host that
names this server (403 otherwise, 400 when HTTP/1.1 has none: DNS rebinding),
and a state-changing request's Origin, when sent, must be this server's own
(403). --public-name adds the names a reverse proxy forwards."""
import http.client
import json
import subprocess

import grd
import scenes


def raw(d, method, path, body=None, headers=None, skip_host=False, version=None):
    c = http.client.HTTPConnection("127.0.0.1", d.port, timeout=30)
    if version:
        c._http_vsn_str = version
    c.putrequest(method, path, skip_host=skip_host, skip_accept_encoding=True)
    for k, v in (headers or {}).items():
        c.putheader(k, v)
    if body is not None:
        c.putheader("Content-Length", str(len(body)))
    c.endheaders()
    if body is not None:
        c.send(body)
    r = c.getresponse()
    data = r.read()
    c.close()
    return r.status, dict(r.getheaders()), data


def expect(d, method, path, status, what, body=None, headers=None, **kw):
    st, h, data = raw(d, method, path, body, headers, **kw)
    ok = st == status
    if ok and status >= 400:
        ok = h.get("Content-Type") == "application/problem+json" and \
            json.loads(data)["status"] == status
    grd.check(ok, f"{what}: {method} {path[:50]} -> {st} (want {status})")
    return st, h, data


def njobs(d):
    return d.get("/jobs").json()["numberMatched"]


P = "/processes/silo-discharge/execution"
body = json.dumps({"inputs": {"scene": scenes.lattice_silo()}}).encode()
d = grd.Daemon().start()
try:
    own = f"127.0.0.1:{d.port}"
    for ctype in ("text/plain", "application/x-www-form-urlencoded",
                  "multipart/form-data; boundary=x", "application/jsonx", None):
        h = {"Content-Type": ctype} if ctype else {}
        expect(d, "POST", P, 415, f"a POST with Content-Type {ctype}", body, h)
    grd.check(njobs(d) == 0, "none of them created a job")
    expect(d, "POST", P, 403, "a JSON POST from a foreign Origin", body,
           {"Content-Type": "application/json", "Origin": "http://evil.example"})
    expect(d, "POST", P, 403, "a JSON POST from Origin null", body,
           {"Content-Type": "application/json", "Origin": "null"})
    expect(d, "POST", P, 403, "an Origin naming another port", body,
           {"Content-Type": "application/json", "Origin": f"http://127.0.0.1:{d.port + 1}"})
    grd.check(njobs(d) == 0, "no job from a foreign origin")
    st, h, data = expect(d, "POST", P, 201, "a JSON POST from the server's own Origin", body,
                         {"Content-Type": "application/json; charset=utf-8",
                          "Origin": f"http://{own}"})
    job = json.loads(data)["jobID"] if st == 201 else "x"
    st, _, _ = raw(d, "POST", P, body, {"Content-Type": "application/json"})
    grd.check(st == 201, f"a JSON POST without Origin (a script, curl) -> {st}")
    expect(d, "DELETE", f"/jobs/{job}", 403, "a DELETE from a foreign Origin",
           headers={"Origin": "http://evil.example"})
    grd.check(d.get(f"/jobs/{job}").json()["status"] != "dismissed", "the job was not dismissed")
    expect(d, "DELETE", f"/jobs/{job}", 415, "a DELETE with a form body", b"a=1",
           {"Content-Type": "text/plain"})
    expect(d, "DELETE", f"/jobs/{job}", 200, "a DELETE from the own Origin",
           headers={"Origin": f"http://{own}"})

    # DNS rebinding: the page's origin is the attacker's name, pointing here.
    expect(d, "GET", "/jobs", 403, "Host attacker.example", skip_host=True,
           headers={"Host": "attacker.example"})
    expect(d, "GET", "/health", 403, "Host with the wrong port", skip_host=True,
           headers={"Host": f"127.0.0.1:{d.port + 1}"})
    expect(d, "GET", "/health", 400, "two Host headers", headers={"Host": "attacker.example"})
    expect(d, "GET", "/jobs", 400, "HTTP/1.1 without Host", skip_host=True)
    for name in (own, f"localhost:{d.port}", f"LOCALHOST:{d.port}", f"[::1]:{d.port}"):
        st, _, _ = raw(d, "GET", "/jobs", skip_host=True, headers={"Host": name})
        grd.check(st == 200, f"Host {name} -> {st}")
    st, _, _ = raw(d, "GET", "/health", skip_host=True, version="HTTP/1.0")
    grd.check(st == 200, f"HTTP/1.0 without Host -> {st}")
finally:
    grd.check(d.stop() == 0, "daemon exits 0")
    d.cleanup()

# Behind a reverse proxy: the public name (and an https Origin) are accepted.
d = grd.Daemon("--public-name", "granary.example.org,granary.example.org:8443").start()
try:
    for name in ("granary.example.org", "granary.example.org:8443"):
        st, _, _ = raw(d, "GET", "/jobs", skip_host=True, headers={"Host": name})
        grd.check(st == 200, f"--public-name: Host {name} -> {st}")
    st, _, _ = raw(d, "POST", P, body, skip_host=True,
                   headers={"Host": "granary.example.org", "Content-Type": "application/json",
                            "Origin": "https://granary.example.org"})
    grd.check(st == 201, f"a POST from https://granary.example.org through the proxy -> {st}")
    expect(d, "GET", "/jobs", 403, "another name still refused", skip_host=True,
           headers={"Host": "example.org"})
finally:
    grd.check(d.stop() == 0, "daemon exits 0")
    d.cleanup()

for bad in ("a,,b", "bad/name", ""):
    p = subprocess.run([grd.GRANARYD, "--public-name", bad, "--data-dir", "/nonexistent/x"],
                       capture_output=True, text=True, timeout=30)
    grd.check(p.returncode == 2 and "--public-name" in p.stderr,
              f"--public-name '{bad}' refused ({p.returncode}: {p.stderr.strip()})")
grd.finish()
