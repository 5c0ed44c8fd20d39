"""The dashboard's static files: index at / for browsers (the JSON landing page
for API clients), content types, pre-compressed .gz for gzip clients, and no
way out of the web directory."""
import gzip
import http.client
import os
import tempfile

import grd

web = tempfile.mkdtemp(prefix="granary-web-")
open(os.path.join(web, "index.html"), "w").write("<!doctype html><title>granary</title>")
os.makedirs(os.path.join(web, "assets"))
js = b"console.log('granary');\n" * 50
open(os.path.join(web, "assets", "app.js"), "wb").write(js)
open(os.path.join(web, "assets", "app.js.gz"), "wb").write(gzip.compress(js))
open(os.path.join(web, ".secret"), "w").write("no")
outside = tempfile.mkdtemp(prefix="granary-outside-")
open(os.path.join(outside, "secret.txt"), "w").write("outside the web dir")
os.symlink(os.path.join(outside, "secret.txt"), os.path.join(web, "leak.txt"))
os.symlink(outside, os.path.join(web, "leakdir"))
os.symlink(os.path.join(web, "assets", "app.js"), os.path.join(web, "alias.js"))


def get(d, path, headers=None):
    c = http.client.HTTPConnection("127.0.0.1", d.port, timeout=10)
    c.request("GET", path, headers=headers or {})
    r = c.getresponse()
    body = r.read()
    c.close()
    return r.status, dict(r.getheaders()), body


d = grd.Daemon("--web-dir", web).start()
try:
    st, h, body = get(d, "/", {"Accept": "text/html,application/xhtml+xml"})
    grd.check(st == 200 and h["Content-Type"].startswith("text/html") and b"granary" in body,
              "a browser gets index.html at /")
    st, h, body = get(d, "/", {"Accept": "application/json"})
    grd.check(st == 200 and h["Content-Type"] == "application/json" and b"links" in body,
              "an API client gets the landing page at /")
    st, h, body = get(d, "/?f=html")
    grd.check(st == 200 and b"<!doctype" in body, "?f=html gives the dashboard")
    st, h, body = get(d, "/assets/app.js")
    grd.check(st == 200 and h["Content-Type"].startswith("text/javascript") and body == js,
              "plain file with its content type")
    st, h, body = get(d, "/assets/app.js", {"Accept-Encoding": "gzip, deflate"})
    grd.check(st == 200 and h.get("Content-Encoding") == "gzip" and
              gzip.decompress(body) == js, "the .gz sibling for gzip clients")
    for bad in ("/.secret", "/assets/../../etc/passwd", "/assets/%2e%2e/index.html",
                "/assets//app.js", "/assets"):
        st, h, body = get(d, bad)
        grd.check(st == 404 and h["Content-Type"] == "application/problem+json",
                  f"{bad} -> {st}")
    # Symbolic links: one leading out of the web dir is not followed, one inside is.
    for bad in ("/leak.txt", "/leakdir/secret.txt"):
        st, h, body = get(d, bad)
        grd.check(st == 404 and b"outside" not in body, f"symlink out of the web dir {bad} -> {st}")
    st, h, body = get(d, "/alias.js")
    grd.check(st == 200 and body == js, f"symlink inside the web dir -> {st}")
    # libmicrohttpd decodes %00 into a string end: the raw path is refused first.
    st, h, body = get(d, "/assets/app.js%00.html")
    grd.check(st == 400 and h["Content-Type"] == "application/problem+json",
              f"/assets/app.js%00.html -> {st} (want 400)")
finally:
    grd.check(d.stop() == 0, "daemon exits 0 on SIGTERM")
    d.cleanup()
grd.finish()
