/* The HTTP layer's request and response as the route handlers see them, and
 * the server's start and stop. Handlers fill a GrdResponse and return; they
 * never run simulation work. */
#ifndef GRD_HTTP_H
#define GRD_HTTP_H

#include <jansson.h>
#include <stddef.h>

#include "app.h"

struct MHD_Connection;

typedef struct GrdRequest {
    GrdApp *app;
    struct MHD_Connection *conn;
    const char *method;
    const char *path; /* decoded path, no query */
    const char *body;
    size_t body_len;
    const char *host; /* the Host the request named, checked to be this server's */
    const char *user; /* the token's name ("" when the server has no tokens) */
    int admin;        /* reads and dismisses every job (always 1 without tokens) */
} GrdRequest;

/* 1 when the request may see the job owned by owner. */
int grd_may_access(const GrdRequest *rq, const char *owner);

typedef struct GrdResponse {
    int status;
    char *body; /* malloc'd, may be NULL */
    size_t len;
    const char *content_type;
    const char *encoding;      /* Content-Encoding, NULL = none */
    const char *disposition;   /* Content-Disposition, NULL = none */
    char disposition_buf[192]; /* room for a disposition built per request */
    char location[128];
    char etag[64];
    char allow[64];
    int retry_after; /* seconds, 0 = none */
    int fd;          /* >= 0: send this file (len bytes) instead of body */
    int close;       /* 1: Connection: close */
} GrdResponse;

/* A query argument or NULL. */
const char *grd_query(const GrdRequest *rq, const char *key);
/* A request header or NULL. */
const char *grd_header(const GrdRequest *rq, const char *key);

/* Responses. grd_json takes (steals) doc. */
void grd_json(GrdResponse *rs, int status, json_t *doc);
void grd_text(GrdResponse *rs, int status, const char *content_type, char *body, size_t len);
/* RFC 9457 problem; type is the last part of the type URI ("no-such-job");
 * pointer may be NULL (no errors member). */
void grd_problem(GrdResponse *rs, const GrdRequest *rq, int status, const char *type,
                 const char *title, const char *pointer, const char *detail, ...)
    __attribute__((format(printf, 7, 8)));

/* The absolute URL of this server as the request named it: http://<Host>
 * (https when a proxy for a --public-name says X-Forwarded-Proto: https). */
void grd_base_url(const GrdRequest *rq, char *out, size_t cap);
/* grd_json, with every "href" that is a path made absolute (grd_base_url). */
void grd_json_links(GrdResponse *rs, const GrdRequest *rq, int status, json_t *doc);

/* 405 with an Allow header. */
void grd_method_not_allowed(const GrdRequest *rq, GrdResponse *rs, const char *allow);

/* Starts serving; returns 0 and the bound port. */
int grd_http_start(GrdApp *app, int *port, char *msg, size_t msglen);
/* Stops accepting and closes every connection. */
void grd_http_stop(void);

/* Loads the job named by a URL segment: 1 found, else 0 with a 404/503 in rs. */
int grd_load_job(const GrdRequest *rq, GrdResponse *rs, const char *id, GrdJob *job);

/* Routes (routes_*.c): each returns 1 when it handled the path. */
int grd_route_meta(const GrdRequest *rq, GrdResponse *rs);
int grd_route_processes(const GrdRequest *rq, GrdResponse *rs);
int grd_route_jobs(const GrdRequest *rq, GrdResponse *rs);
int grd_route_results(const GrdRequest *rq, GrdResponse *rs);
int grd_route_static(const GrdRequest *rq, GrdResponse *rs);

#endif
