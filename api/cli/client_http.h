/* HTTP for the daemon client commands: where the daemon is, the token, and one
 * request at a time through libcurl. */
#ifndef GRANARY_CLIENT_HTTP_H
#define GRANARY_CLIENT_HTTP_H

#include <stddef.h>
#include <stdio.h>

typedef struct ClientConn {
    char url[512];   /* base URL without a trailing slash */
    char token[256]; /* "" = none */
} ClientConn;

typedef struct ClientReply {
    long status; /* HTTP status, 0 when the request did not complete */
    char *body;  /* NUL-terminated (malloc'd), or NULL when streamed to a file */
    size_t len;
    char etag[128];
    char error[2048]; /* transport error, "" when status > 0 */
} ClientReply;

/* Defaults: GRANARY_URL or http://127.0.0.1:8080, GRANARY_TOKEN. */
void client_conn_init(ClientConn *c);
/* Consumes --url/--token (with their values) at argv[*i]; 1 when it did, 0 when
 * argv[*i] is not one of them, -1 when the value is missing. */
int client_conn_option(ClientConn *c, int argc, char **argv, int *i);

/* One request. body may be NULL; if_none_match may be NULL; out, when not
 * NULL, receives the body of a 2xx reply instead of reply->body. Returns 0
 * when an HTTP reply arrived (any status), -1 otherwise (reply->error says why). */
int client_request(const ClientConn *c, const char *method, const char *path, const char *body,
                   const char *if_none_match, FILE *out, ClientReply *reply);
void client_reply_free(ClientReply *r);

/* Prints a problem+json reply (title, detail, the first pointer) or the
 * transport error on stderr, prefixed by what. */
void client_print_error(const char *what, const ClientReply *r);

#endif
