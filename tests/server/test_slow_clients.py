"""Slow and many clients: a deadline for a request's headers and for its body
(not an idle timeout: the slow clients here keep sending a byte now and then),
503 problem+json with Retry-After past the per-address limit instead of a
silent close, and an early 413 from a declared Content-Length, before any body
is read and without a 100 Continue. Loopback only; every socket has a timeout
and the whole test takes about 15 s."""
import json
import socket
import time

import grd

HEADER_S, BODY_S, PER_IP = 2.0, 3.0, 6


def connect(d):
    s = socket.create_connection(("127.0.0.1", d.port), timeout=10)
    s.settimeout(10)
    return s


def read_answer(s, limit=10.0):
    """Everything the server sends until it closes (or limit seconds pass)."""
    data = b""
    t0 = time.time()
    s.settimeout(0.5)
    while time.time() - t0 < limit:
        try:
            got = s.recv(65536)
        except socket.timeout:
            continue
        except ConnectionResetError:
            break
        if not got:
            break
        data += got
    return data


def status_of(data):
    try:
        return int(data.split(b" ", 2)[1])
    except (IndexError, ValueError):
        return None


def problem_of(data):
    head, _, body = data.partition(b"\r\n\r\n")
    return head.decode(errors="replace"), (json.loads(body) if body.startswith(b"{") else None)


def trickle(socks, payload_of, seconds):
    """Sends one byte to each socket every 0.25 s for seconds; returns, per
    socket, when it was found closed (None when still open)."""
    t0 = time.time()
    closed = [None] * len(socks)
    i = 0
    while time.time() - t0 < seconds and None in closed:
        for k, s in enumerate(socks):
            if closed[k] is not None:
                continue
            p = payload_of(i)
            try:
                s.send(p)
            except OSError:
                closed[k] = time.time() - t0
        i += 1
        time.sleep(0.25)
    return closed


d = grd.Daemon("--header-timeout", str(HEADER_S), "--body-timeout", str(BODY_S),
               "--per-ip", str(PER_IP)).start()
try:
    host = f"127.0.0.1:{d.port}"
    # Slow headers: PER_IP connections each sending one byte every 0.25 s.
    slow = [connect(d) for _ in range(PER_IP)]
    for s in slow:
        s.send(b"GET /health HTTP/1.1\r\nHost: " + host.encode() + b"\r\n")
    time.sleep(0.3)
    # The address is at its limit: a normal request is answered 503.
    r = d.get("/health")
    grd.check(r.status == 503, f"past the per-address limit -> {r.status} (want 503)")
    grd.check(r.headers.get("Content-Type") == "application/problem+json",
              "the 503 is problem+json")
    grd.check(int(r.headers.get("Retry-After") or 0) >= 1,
              f"the 503 has Retry-After ({r.headers.get('Retry-After')})")
    grd.check(b"at most 6" in r.body, "the 503 names the limit")
    t0 = time.time()
    closed = trickle(slow, lambda i: b"X-Slow-%d: 1\r\n" % i if i % 8 == 0 else b"x",
                     HEADER_S + 6)
    grd.check(all(c is not None for c in closed),
              f"slow-header connections closed although they kept sending ({closed})")
    grd.check(all(c is not None and c < HEADER_S + 2 for c in closed),
              f"closed within the header deadline {HEADER_S} s + 2 s (at {closed})")
    answers = [read_answer(s, 2) for s in slow]
    n408 = sum(status_of(a) == 408 for a in answers)
    grd.check(n408 >= 1, f"a slow-header connection is told 408 ({n408} of {len(slow)})")
    for s in slow:
        s.close()
    time.sleep(0.3)
    r = d.get("/health")
    grd.check(r.status == 200, f"the address is served again after the deadline ({r.status})")

    # Slow body: the headers arrive, the body trickles.
    s = connect(d)
    s.send(b"POST /processes/silo-discharge/execution HTTP/1.1\r\nHost: " + host.encode() +
           b"\r\nContent-Type: application/json\r\nContent-Length: 1000\r\n\r\n{")
    closed = trickle([s], lambda i: b" ", BODY_S + 6)
    grd.check(closed[0] is not None and closed[0] < BODY_S + 2,
              f"a slow body is cut at the body deadline {BODY_S} s (+2 s; at {closed[0]})")
    s.close()

    # Keep-alive: a connection that finished a request and stays idle is
    # closed at the header deadline, silently (no stale 408 for the next one).
    s = connect(d)
    s.send(b"GET /health HTTP/1.1\r\nHost: " + host.encode() + b"\r\n\r\n")
    first = b""
    while b"\r\n\r\n" not in first:
        first += s.recv(4096)
    t0 = time.time()
    rest = read_answer(s, HEADER_S + 4)
    took = time.time() - t0
    grd.check(status_of(first) == 200, "the keep-alive request is served")
    grd.check(took < HEADER_S + 2, f"an idle keep-alive connection closes at the header "
                                   f"deadline ({took:.1f} s)")
    grd.check(b"408" not in rest, "without a 408 nobody asked for")
    s.close()

    # Early 413: a declared 1e12-byte body with Expect: 100-continue.
    for clen, expect in ((10 ** 12, True), (200 << 20, False)):
        s = connect(d)
        s.send(b"POST /processes/silo-discharge/execution HTTP/1.1\r\nHost: " + host.encode() +
               b"\r\nContent-Type: application/json\r\nContent-Length: %d\r\n" % clen +
               (b"Expect: 100-continue\r\n" if expect else b"") + b"\r\n")
        t0 = time.time()
        a = read_answer(s, 5)
        took = time.time() - t0
        head, doc = problem_of(a)
        grd.check(status_of(a) == 413, f"Content-Length {clen} -> {status_of(a)} before any "
                                       f"body (want 413)")
        grd.check(b"100 Continue" not in a, "no 100 Continue granted for it")
        grd.check(doc is not None and doc.get("status") == 413 and
                  "application/problem+json" in head, "the 413 is problem+json")
        grd.check(took < 2, f"answered at once ({took:.2f} s), the connection closed")
        s.close()

    # An ordinary body still works, and Expect: 100-continue is granted for it.
    s = connect(d)
    body = b'{"inputs": {}}'
    s.send(b"POST /processes/silo-discharge/execution HTTP/1.1\r\nHost: " + host.encode() +
           b"\r\nContent-Type: application/json\r\nContent-Length: %d\r\n"
           b"Expect: 100-continue\r\n\r\n" % len(body))
    s.settimeout(5)
    cont = s.recv(4096)
    grd.check(cont.startswith(b"HTTP/1.1 100"), f"100 Continue for a small body ({cont[:20]!r})")
    s.send(body)
    s.send(b"")
    a = b""
    while b"}" not in a:
        got = s.recv(4096)
        if not got:
            break
        a += got
    grd.check(status_of(a) == 400, f"and the body is read and judged ({status_of(a)})")
    s.close()
    grd.check(d.get("/health").status == 200, "daemon healthy")
finally:
    rc = d.stop()
    grd.check(rc == 0, f"daemon exits 0 on SIGTERM (got {rc})")
    d.cleanup()
grd.finish()
