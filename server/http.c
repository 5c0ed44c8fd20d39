/* The HTTP server (libmicrohttpd): connection limits, request bodies, the
 * bearer token, dispatch to the routes, conditional GETs and the conversion of
 * a GrdResponse into an MHD response.
 *
 * Bodies are accumulated by the chunk calls and capped at cfg.max_body; the
 * answer (413 when over) is queued only in the final call, since MHD ignores a
 * response queued during a chunk call. Every error is problem+json, also for
 * routes nobody knows. */
#include "http.h"

#include <arpa/inet.h>
#include <microhttpd.h>
#include <netinet/in.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

static struct MHD_Daemon *daemon_ = NULL;

typedef struct ConnState {
    char *buf;
    size_t len, cap;
    int too_big;
} ConnState;

const char *grd_query(const GrdRequest *rq, const char *key)
{
    return MHD_lookup_connection_value(rq->conn, MHD_GET_ARGUMENT_KIND, key);
}

const char *grd_header(const GrdRequest *rq, const char *key)
{
    return MHD_lookup_connection_value(rq->conn, MHD_HEADER_KIND, key);
}

void grd_text(GrdResponse *rs, int status, const char *content_type, char *body, size_t len)
{
    free(rs->body);
    rs->status = status;
    rs->content_type = content_type;
    rs->body = body;
    rs->len = len;
}

void grd_json(GrdResponse *rs, int status, json_t *doc)
{
    char *s = doc ? json_dumps(doc, JSON_COMPACT | JSON_REAL_PRECISION(17)) : NULL;
    json_decref(doc);
    if (!s) {
        static const char oom[] = "{\"type\":\"about:blank\",\"title\":\"Internal Server Error\","
                                  "\"status\":500,\"detail\":\"cannot build the response\"}";
        grd_text(rs, 500, "application/problem+json", strdup(oom), sizeof oom - 1);
        return;
    }
    grd_text(rs, status, "application/json", s, strlen(s));
}

void grd_problem(GrdResponse *rs, const GrdRequest *rq, int status, const char *type,
                 const char *title, const char *pointer, const char *detail, ...)
{
    char d[1024], t[160];
    va_list ap;
    va_start(ap, detail);
    vsnprintf(d, sizeof d, detail, ap);
    va_end(ap);
    snprintf(t, sizeof t, "https://granary.dev/problems/%s", type);
    json_t *doc = json_pack("{s:s,s:s,s:i,s:s,s:s}", "type", t, "title", title, "status", status,
                            "detail", d, "instance", rq && rq->path ? rq->path : "/");
    if (doc && pointer) {
        json_object_set_new(doc, "errors",
                            json_pack("[{s:s,s:s}]", "pointer", pointer, "detail", d));
    }
    grd_json(rs, status, doc);
    if (rs->status == status) {
        rs->content_type = "application/problem+json";
    }
}

void grd_method_not_allowed(const GrdRequest *rq, GrdResponse *rs, const char *allow)
{
    grd_problem(rs, rq, 405, "method-not-allowed", "Method Not Allowed", NULL,
                "%s is not allowed on %s (allowed: %s)", rq->method, rq->path, allow);
    snprintf(rs->allow, sizeof rs->allow, "%s", allow);
}

/* Paths served without the token: the health probe and the dashboard files. */
static int is_api_path(const char *p)
{
    return strcmp(p, "/") == 0 || strcmp(p, "/conformance") == 0 || strcmp(p, "/metrics") == 0 ||
           strcmp(p, "/processes") == 0 || strncmp(p, "/processes/", 11) == 0 ||
           strcmp(p, "/jobs") == 0 || strncmp(p, "/jobs/", 6) == 0;
}

static int token_ok(const GrdRequest *rq)
{
    const char *want = rq->app->cfg.token;
    const char *auth = grd_header(rq, MHD_HTTP_HEADER_AUTHORIZATION);
    if (!auth || strncmp(auth, "Bearer ", 7) != 0) {
        return 0;
    }
    const char *got = auth + 7;
    size_t wl = strlen(want), gl = strlen(got);
    /* Constant time in the token's length: no early exit on the first mismatch. */
    unsigned diff = (unsigned)(wl ^ gl);
    for (size_t i = 0; i < wl; i++) {
        diff |= (unsigned)(want[i] ^ (i < gl ? got[i] : 0));
    }
    return diff == 0;
}

/* 1 when the client asked for HTML (a browser opening "/"). */
static int wants_html(const GrdRequest *rq)
{
    const char *f = grd_query(rq, "f");
    if (f) {
        return strcmp(f, "html") == 0;
    }
    const char *acc = grd_header(rq, MHD_HTTP_HEADER_ACCEPT);
    return acc && strstr(acc, "text/html") != NULL;
}

static void dispatch(const GrdRequest *rq, GrdResponse *rs)
{
    int is_get = strcmp(rq->method, "GET") == 0 || strcmp(rq->method, "HEAD") == 0;
    if (is_get && strcmp(rq->path, "/") == 0 && wants_html(rq) && grd_route_static(rq, rs)) {
        return;
    }
    if (rq->app->cfg.token[0] && is_api_path(rq->path) && !token_ok(rq)) {
        grd_problem(rs, rq, 401, "unauthorized", "Unauthorized", NULL,
                    "this server needs 'Authorization: Bearer <token>'");
        return;
    }
    if (grd_route_meta(rq, rs) || grd_route_processes(rq, rs) || grd_route_results(rq, rs) ||
        grd_route_jobs(rq, rs)) {
        return;
    }
    if (is_get && grd_route_static(rq, rs)) {
        return;
    }
    grd_problem(rs, rq, 404, "not-found", "Not Found", NULL, "no resource at %s", rq->path);
}

static enum MHD_Result send_response(struct MHD_Connection *c, const GrdRequest *rq,
                                     GrdResponse *rs)
{
    struct MHD_Response *r;
    const char *inm = grd_header(rq, MHD_HTTP_HEADER_IF_NONE_MATCH);
    /* If-None-Match may list several tags or "*" (RFC 9110 13.1.2). */
    int not_modified = rs->status == 200 && rs->etag[0] && inm &&
                       (strstr(inm, rs->etag) != NULL || strcmp(inm, "*") == 0);
    if (not_modified) {
        if (rs->fd >= 0) {
            close(rs->fd);
            rs->fd = -1;
        }
        r = MHD_create_response_from_buffer(0, "", MHD_RESPMEM_PERSISTENT);
        rs->status = 304;
    } else if (rs->fd >= 0) {
        r = MHD_create_response_from_fd(rs->len, rs->fd); /* takes the fd */
        if (!r) {
            close(rs->fd);
        }
        rs->fd = -1;
    } else {
        r = MHD_create_response_from_buffer(rs->len, rs->body ? rs->body : "",
                                            MHD_RESPMEM_MUST_COPY);
    }
    if (!r) {
        return MHD_NO;
    }
    if (!not_modified && rs->content_type) {
        MHD_add_response_header(r, MHD_HTTP_HEADER_CONTENT_TYPE, rs->content_type);
    }
    if (!not_modified && rs->encoding) {
        MHD_add_response_header(r, MHD_HTTP_HEADER_CONTENT_ENCODING, rs->encoding);
    }
    if (!not_modified && rs->disposition) {
        MHD_add_response_header(r, MHD_HTTP_HEADER_CONTENT_DISPOSITION, rs->disposition);
    }
    if (rs->location[0]) {
        MHD_add_response_header(r, MHD_HTTP_HEADER_LOCATION, rs->location);
    }
    if (rs->etag[0]) {
        MHD_add_response_header(r, MHD_HTTP_HEADER_ETAG, rs->etag);
        MHD_add_response_header(r, MHD_HTTP_HEADER_CACHE_CONTROL, "no-cache");
    }
    if (rs->allow[0]) {
        MHD_add_response_header(r, MHD_HTTP_HEADER_ALLOW, rs->allow);
    }
    if (rs->retry_after > 0) {
        char ra[16];
        snprintf(ra, sizeof ra, "%d", rs->retry_after);
        MHD_add_response_header(r, MHD_HTTP_HEADER_RETRY_AFTER, ra);
    }
    if (rs->status == 401) {
        MHD_add_response_header(r, MHD_HTTP_HEADER_WWW_AUTHENTICATE, "Bearer realm=\"granary\"");
    }
    enum MHD_Result ret = MHD_queue_response(c, (unsigned)rs->status, r);
    MHD_destroy_response(r);
    int cls = rs->status / 100;
    if (cls >= 1 && cls < GRD_HTTP_CLASSES) {
        atomic_fetch_add(&rq->app->http_requests[cls], 1);
    }
    return ret;
}

static enum MHD_Result on_request(void *cls, struct MHD_Connection *c, const char *url,
                                  const char *method, const char *version, const char *upload_data,
                                  size_t *upload_data_size, void **req_cls)
{
    GrdApp *app = cls;
    (void)version;
    ConnState *st = *req_cls;
    if (!st) {
        st = calloc(1, sizeof *st);
        if (!st) {
            return MHD_NO;
        }
        *req_cls = st;
        return MHD_YES;
    }
    if (*upload_data_size) {
        size_t n = *upload_data_size;
        *upload_data_size = 0;
        if (st->too_big || st->len + n > app->cfg.max_body) {
            st->too_big = 1; /* keep reading and dropping; answer at the end */
            return MHD_YES;
        }
        if (st->len + n + 1 > st->cap) {
            size_t cap = st->cap ? st->cap : 4096;
            while (cap < st->len + n + 1) {
                cap *= 2;
            }
            char *nb = realloc(st->buf, cap);
            if (!nb) {
                return MHD_NO;
            }
            st->buf = nb;
            st->cap = cap;
        }
        memcpy(st->buf + st->len, upload_data, n);
        st->len += n;
        st->buf[st->len] = '\0';
        return MHD_YES;
    }
    GrdRequest rq = {.app = app,
                     .conn = c,
                     .method = method,
                     .path = url,
                     .body = st->buf ? st->buf : "",
                     .body_len = st->len};
    GrdResponse rs;
    memset(&rs, 0, sizeof rs);
    rs.fd = -1;
    if (st->too_big) {
        grd_problem(&rs, &rq, 413, "payload-too-large", "Content Too Large", NULL,
                    "the request body exceeds the limit of %zu bytes", app->cfg.max_body);
    } else {
        dispatch(&rq, &rs);
    }
    enum MHD_Result ret = send_response(c, &rq, &rs);
    free(rs.body);
    if (rs.fd >= 0) {
        close(rs.fd);
    }
    return ret;
}

static void on_completed(void *cls, struct MHD_Connection *c, void **req_cls,
                         enum MHD_RequestTerminationCode toe)
{
    (void)cls;
    (void)c;
    (void)toe;
    ConnState *st = *req_cls;
    if (st) {
        free(st->buf);
        free(st);
        *req_cls = NULL;
    }
}

int grd_http_start(GrdApp *app, int *port, char *msg, size_t msglen)
{
    struct sockaddr_in sa;
    memset(&sa, 0, sizeof sa);
    sa.sin_family = AF_INET;
    sa.sin_port = htons((uint16_t)app->cfg.port);
    if (inet_pton(AF_INET, app->cfg.listen_host, &sa.sin_addr) != 1) {
        snprintf(msg, msglen, "bad listen address %s", app->cfg.listen_host);
        return -1;
    }
    daemon_ = MHD_start_daemon(
        MHD_USE_AUTO_INTERNAL_THREAD | MHD_USE_ERROR_LOG, 0, NULL, NULL, on_request, app,
        MHD_OPTION_SOCK_ADDR, (const struct sockaddr *)&sa, MHD_OPTION_THREAD_POOL_SIZE,
        (unsigned)app->cfg.http_threads, MHD_OPTION_CONNECTION_TIMEOUT,
        (unsigned)app->cfg.connection_timeout_s, MHD_OPTION_PER_IP_CONNECTION_LIMIT,
        (unsigned)app->cfg.per_ip_limit, MHD_OPTION_CONNECTION_LIMIT, 1000u,
        MHD_OPTION_CONNECTION_MEMORY_LIMIT, (size_t)(64 * 1024), MHD_OPTION_NOTIFY_COMPLETED,
        on_completed, app, MHD_OPTION_END);
    if (!daemon_) {
        snprintf(msg, msglen, "cannot listen on %s:%d (in use, or not permitted)",
                 app->cfg.listen_host, app->cfg.port);
        return -1;
    }
    const union MHD_DaemonInfo *info = MHD_get_daemon_info(daemon_, MHD_DAEMON_INFO_BIND_PORT);
    *port = info ? (int)info->port : app->cfg.port;
    return 0;
}

void grd_http_stop(void)
{
    if (daemon_) {
        MHD_stop_daemon(daemon_);
        daemon_ = NULL;
    }
}
