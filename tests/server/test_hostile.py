"""Hostile input: malformed and oversized bodies, wrong types, huge numbers,
deep nesting, unknown routes, bad ids, path tricks and wrong methods each get
the right 4xx as problem+json, and the daemon keeps serving. Also the bearer
token and the refusal to listen beyond loopback without one."""
import http.client
import json
import os
import socket
import subprocess

import grd
import scenes


def raw(d, method, path, body=None, headers=None):
    c = http.client.HTTPConnection("127.0.0.1", d.port, timeout=30)
    c.putrequest(method, path, skip_accept_encoding=True)
    if body is not None and "Content-Type" not in (headers or {}):
        c.putheader("Content-Type", "application/json")
    for k, v in (headers or {}).items():
        c.putheader(k, v)
    if body is not None and "Transfer-Encoding" not in (headers or {}):
        c.putheader("Content-Length", str(len(body)))
    c.endheaders()
    if body is not None:
        c.send(body)
    r = c.getresponse()
    data = r.read()
    c.close()
    return r.status, dict(r.getheaders()), data


def expect(d, method, path, status, what, body=None, headers=None, pointer=None):
    st, h, data = raw(d, method, path, body, headers)
    ok = st == status
    ctype = h.get("Content-Type", "")
    if ok and status >= 400 and status != 431:
        ok = ctype == "application/problem+json"
        if ok:
            doc = json.loads(data)
            ok = doc["status"] == status and doc["type"] and doc["detail"]
            if ok and pointer is not None:
                ptr = doc.get("errors", [{}])[0].get("pointer")
                ok = ptr == pointer
                if not ok:
                    what += f" (pointer {ptr!r})"
    grd.check(ok, f"{what}: {method} {path[:60]} -> {st} (want {status})")
    return st, h, data


def execution(body):
    return body if isinstance(body, bytes) else json.dumps(body).encode()


d = grd.Daemon("--max-grains", "5000").start()
try:
    P = "/processes/silo-discharge/execution"
    good = scenes.lattice_silo()
    expect(d, "POST", P, 400, "not JSON", b"{this is not json", pointer="#")
    expect(d, "POST", P, 400, "truncated JSON", b'{"inputs": {"scene": {', pointer="#")
    expect(d, "POST", P, 400, "empty body", b"", pointer="#")
    expect(d, "POST", P, 400, "duplicate keys", b'{"inputs": {}, "inputs": {}}', pointer="#")
    expect(d, "POST", P, 400, "array body", execution([1, 2]), pointer="#")
    expect(d, "POST", P, 400, "no inputs", execution({"scene": good}), pointer="#/scene")
    expect(d, "POST", P, 400, "inputs not an object", execution({"inputs": 3}),
           pointer="#/inputs")
    expect(d, "POST", P, 400, "scene a string", execution({"inputs": {"scene": "x"}}),
           pointer="#/inputs/scene")
    expect(d, "POST", P, 400, "priority a string",
           execution({"inputs": {"scene": good, "priority": "high"}}),
           pointer="#/inputs/priority")
    expect(d, "POST", P, 400, "priority huge",
           execution({"inputs": {"scene": good, "priority": 10 ** 30}}), pointer="#")
    expect(d, "POST", P, 400, "unknown input",
           execution({"inputs": {"scene": good, "colour": "red"}}), pointer="#/inputs/colour")
    expect(d, "POST", P, 400, "overweights on a single discharge",
           execution({"inputs": {"scene": good, "overweights": [1]}}),
           pointer="#/inputs/overweights")
    silo = {"silo": {"silo_diameter": 0.01, "orifice_diameter": 0.02, "grain_diameter": 0.001,
                     "grain_count": 100}}
    st, h, data = expect(d, "POST", P, 400, "orifice wider than the silo",
                         execution({"inputs": {"scene": silo}}),
                         pointer="#/inputs/scene/silo/orifice_diameter")
    silo["silo"].update(orifice_diameter=0.005, grain_count=10 ** 12)
    expect(d, "POST", P, 400, "10^12 grains", execution({"inputs": {"scene": silo}}))
    silo["silo"]["grain_count"] = 6000
    st, h, data = expect(d, "POST", P, 400, "beyond --max-grains",
                         execution({"inputs": {"scene": silo}}))
    grd.check(b"5000" in data, "the detail names the limit")
    silo["silo"].update(grain_count=100, discharge_max_time=1e12)
    expect(d, "POST", P, 400, "beyond --max-steps", execution({"inputs": {"scene": silo}}))
    silo["silo"].update(discharge_max_time=1e300 * 10)  # inf is not JSON: json.dumps writes Infinity
    expect(d, "POST", P, 400, "Infinity is not JSON", execution({"inputs": {"scene": silo}}))
    expect(d, "POST", P, 400, "1e999", b'{"inputs": {"scene": {"seed": 1e999}}}')
    deep = b'{"inputs": {"scene": {"a": ' + b"[" * 60 + b"]" * 60 + b"}}}"
    expect(d, "POST", P, 400, "60 levels deep", deep, pointer="#")
    deeper = b"[" * 200000 + b"]" * 200000
    expect(d, "POST", P, 400, "200000 levels deep", deeper, pointer="#")
    # A declared 9 MiB body is refused from its Content-Length, before it is sent.
    s = socket.create_connection(("127.0.0.1", d.port), timeout=30)
    s.sendall(b"POST %s HTTP/1.1\r\nHost: 127.0.0.1:%d\r\nContent-Type: application/json\r\n"
              b"Content-Length: %d\r\n\r\n" % (P.encode(), d.port, 9 << 20))
    answer = b""
    while True:
        got = s.recv(65536)
        if not got:
            break
        answer += got
    s.close()
    grd.check(answer.startswith(b"HTTP/1.1 413") and b"application/problem+json" in answer,
              f"9 MiB declared body -> {answer[:12]!r} (want 413 problem+json)")
    # Chunked upload: no Content-Length, the cap applies while reading.
    c = http.client.HTTPConnection("127.0.0.1", d.port, timeout=30)
    c.putrequest("POST", P)
    c.putheader("Transfer-Encoding", "chunked")
    c.putheader("Content-Type", "application/json")
    c.endheaders()
    chunk = b"x" * (1 << 20)
    try:
        for _ in range(10):
            c.send(b"%x\r\n%s\r\n" % (len(chunk), chunk))
        c.send(b"0\r\n\r\n")
        r = c.getresponse()
        grd.check(r.status == 413, f"10 MiB chunked body -> {r.status} (want 413)")
    except (BrokenPipeError, ConnectionResetError):
        grd.check(True, "10 MiB chunked body: connection closed by the server")
    c.close()

    expect(d, "GET", "/nonsense", 404, "unknown route")
    expect(d, "GET", "/processes/nope", 404, "unknown process")
    expect(d, "POST", "/processes/nope/execution", 404, "execute an unknown process", b"{}")
    expect(d, "GET", "/jobs/xyz", 404, "bad job id")
    expect(d, "GET", "/jobs/00000000-0000-4000-8000-000000000000", 404, "unknown job id")
    expect(d, "GET", "/jobs/ABCDEF00-0000-4000-8000-000000000000", 404, "uppercase id")
    expect(d, "GET", "/jobs/00000000-0000-4000-8000-000000000000/results", 404,
           "results of an unknown job")
    expect(d, "GET", "/jobs/../../etc/passwd", 404, "dot-dot in a job path")
    expect(d, "GET", "/jobs/%2e%2e%2f%2e%2e%2fetc%2fpasswd", 404, "encoded dot-dot")
    expect(d, "GET", "/jobs/x/results/../../../../etc/passwd", 404, "dot-dot after results")
    expect(d, "GET", "/../../../../etc/passwd", 404, "dot-dot at the root")
    expect(d, "GET", "/%2e%2e/%2e%2e/etc/passwd", 404, "encoded dot-dot at the root")
    expect(d, "GET", "/.git/config", 404, "hidden files")
    expect(d, "GET", "/jobs/" + "a" * 5000, 404, "a 5000-character id")
    st, _, _ = raw(d, "GET", "/", headers={"X-Big": "y" * 100000})
    grd.check(st in (400, 413, 431), f"a 100 kB header -> {st}")
    expect(d, "GET", "/jobs?limit=abc", 400, "limit not a number", pointer="#/query/limit")
    expect(d, "GET", "/jobs?limit=0", 400, "limit 0", pointer="#/query/limit")
    expect(d, "GET", "/jobs?offset=-1", 400, "negative offset", pointer="#/query/offset")
    expect(d, "GET", "/jobs?status=bogus", 400, "unknown status", pointer="#/query/status")

    _, h, _ = expect(d, "PUT", "/jobs", 405, "PUT /jobs")
    grd.check("GET" in h.get("Allow", ""), "405 names the allowed methods")
    expect(d, "DELETE", "/processes", 405, "DELETE /processes")
    expect(d, "GET", P, 405, "GET on execution")
    expect(d, "POST", "/jobs/00000000-0000-4000-8000-000000000000", 405, "POST on a job", b"{}")
    expect(d, "PATCH", "/health", 405, "PATCH /health")

    # A half-open connection must not pin a worker: another request still works.
    s = socket.create_connection(("127.0.0.1", d.port))
    s.sendall(b"POST " + P.encode() + b" HTTP/1.1\r\nHost: 127.0.0.1:%d\r\n"
              b"Content-Type: application/json\r\nContent-Length: 100\r\n\r\n{" % d.port)
    grd.check(d.get("/health").status == 200, "serving while a client stalls mid-body")
    s.close()

    r = d.submit(good)
    grd.check(r.status == 201, "a good scene is still accepted after all that")
    grd.check(d.get("/health").json()["status"] == "ok", "daemon healthy")
finally:
    rc = d.stop()
    grd.check(rc == 0, f"daemon exits 0 on SIGTERM (got {rc})")
    d.cleanup()

# The bearer token.
t = grd.Daemon("--token", "s3cret").start()
try:
    expect(t, "GET", "/jobs", 401, "no token")
    expect(t, "GET", "/jobs", 401, "wrong token", headers={"Authorization": "Bearer nope"})
    expect(t, "POST", "/processes/silo-discharge/execution", 401, "submit without a token",
           b"{}")
    st, _, _ = raw(t, "GET", "/jobs", headers={"Authorization": "Bearer s3cret"})
    grd.check(st == 200, "right token -> 200")
    st, _, _ = raw(t, "GET", "/health")
    grd.check(st == 200, "health needs no token")
finally:
    grd.check(t.stop() == 0, "token daemon exits 0")
    t.cleanup()

# Beyond loopback without a token: refuse to start.
p = subprocess.run([grd.GRANARYD, "--listen", "0.0.0.0:0", "--data-dir",
                    os.path.join(os.environ.get("TMPDIR", "/tmp"), "granaryd-never")],
                   capture_output=True, text=True, timeout=30)
grd.check(p.returncode != 0 and "token" in p.stderr,
          f"0.0.0.0 without a token refused (rc {p.returncode}: {p.stderr.strip()})")
grd.finish()
