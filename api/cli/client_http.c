/* libcurl requests of the daemon client: bearer token, JSON bodies, the ETag
 * of a reply, and bodies either kept in memory or streamed to a file (result
 * files can be large). */
#include "client_http.h"

#include <curl/curl.h>
#include <jansson.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>

void client_conn_init(ClientConn *c)
{
    const char *u = getenv("GRANARY_URL");
    const char *t = getenv("GRANARY_TOKEN");
    snprintf(c->url, sizeof c->url, "%s", u && *u ? u : "http://127.0.0.1:8080");
    snprintf(c->token, sizeof c->token, "%s", t ? t : "");
    size_t n = strlen(c->url);
    while (n > 0 && c->url[n - 1] == '/') {
        c->url[--n] = '\0';
    }
}

int client_conn_option(ClientConn *c, int argc, char **argv, int *i)
{
    const char *a = argv[*i];
    int is_url = strcmp(a, "--url") == 0, is_token = strcmp(a, "--token") == 0;
    if (!is_url && !is_token) {
        return 0;
    }
    if (*i + 1 >= argc) {
        fprintf(stderr, "granary: %s needs a value\n", a);
        return -1;
    }
    const char *v = argv[++*i];
    if (is_url) {
        snprintf(c->url, sizeof c->url, "%s", v);
        size_t n = strlen(c->url);
        while (n > 0 && c->url[n - 1] == '/') {
            c->url[--n] = '\0';
        }
    } else {
        snprintf(c->token, sizeof c->token, "%s", v);
    }
    return 1;
}

typedef struct Sink {
    ClientReply *reply;
    FILE *out;
    CURL *curl;
    int failed;
} Sink;

static size_t on_body(char *data, size_t size, size_t nmemb, void *user)
{
    Sink *s = user;
    size_t n = size * nmemb;
    long code = 0;
    curl_easy_getinfo(s->curl, CURLINFO_RESPONSE_CODE, &code);
    if (s->out && code >= 200 && code < 300) {
        return fwrite(data, 1, n, s->out) == n ? n : 0;
    }
    char *nb = realloc(s->reply->body, s->reply->len + n + 1);
    if (!nb) {
        s->failed = 1;
        return 0;
    }
    memcpy(nb + s->reply->len, data, n);
    s->reply->body = nb;
    s->reply->len += n;
    nb[s->reply->len] = '\0';
    return n;
}

static size_t on_header(char *data, size_t size, size_t nmemb, void *user)
{
    ClientReply *r = user;
    size_t n = size * nmemb;
    if (n > 5 && strncasecmp(data, "ETag:", 5) == 0) {
        const char *v = data + 5;
        while (*v == ' ') {
            v++;
        }
        size_t len = (size_t)(data + n - v);
        while (len > 0 && (v[len - 1] == '\r' || v[len - 1] == '\n')) {
            len--;
        }
        if (len < sizeof r->etag) {
            memcpy(r->etag, v, len);
            r->etag[len] = '\0';
        }
    }
    return n;
}

int client_request(const ClientConn *c, const char *method, const char *path, const char *body,
                   const char *if_none_match, FILE *out, ClientReply *reply)
{
    memset(reply, 0, sizeof *reply);
    static int initialised = 0;
    if (!initialised) {
        if (curl_global_init(CURL_GLOBAL_DEFAULT) != CURLE_OK) {
            snprintf(reply->error, sizeof reply->error, "cannot initialise libcurl");
            return -1;
        }
        initialised = 1;
    }
    CURL *curl = curl_easy_init();
    if (!curl) {
        snprintf(reply->error, sizeof reply->error, "cannot initialise libcurl");
        return -1;
    }
    char url[1536], auth[300], inm[200];
    snprintf(url, sizeof url, "%s%s", c->url, path);
    struct curl_slist *h = NULL;
    h = curl_slist_append(h, "Accept: application/json");
    if (body) {
        h = curl_slist_append(h, "Content-Type: application/json");
    }
    if (c->token[0]) {
        snprintf(auth, sizeof auth, "Authorization: Bearer %s", c->token);
        h = curl_slist_append(h, auth);
    }
    if (if_none_match && *if_none_match) {
        snprintf(inm, sizeof inm, "If-None-Match: %s", if_none_match);
        h = curl_slist_append(h, inm);
    }
    Sink sink = {.reply = reply, .out = out, .curl = curl};
    curl_easy_setopt(curl, CURLOPT_URL, url);
    curl_easy_setopt(curl, CURLOPT_CUSTOMREQUEST, method);
    curl_easy_setopt(curl, CURLOPT_HTTPHEADER, h);
    curl_easy_setopt(curl, CURLOPT_WRITEFUNCTION, on_body);
    curl_easy_setopt(curl, CURLOPT_WRITEDATA, &sink);
    curl_easy_setopt(curl, CURLOPT_HEADERFUNCTION, on_header);
    curl_easy_setopt(curl, CURLOPT_HEADERDATA, reply);
    curl_easy_setopt(curl, CURLOPT_CONNECTTIMEOUT, 10L);
    curl_easy_setopt(curl, CURLOPT_NOSIGNAL, 1L);
    if (body) {
        curl_easy_setopt(curl, CURLOPT_POSTFIELDS, body);
        curl_easy_setopt(curl, CURLOPT_POSTFIELDSIZE_LARGE, (curl_off_t)strlen(body));
    }
    CURLcode rc = curl_easy_perform(curl);
    if (rc == CURLE_OK) {
        curl_easy_getinfo(curl, CURLINFO_RESPONSE_CODE, &reply->status);
    } else {
        snprintf(reply->error, sizeof reply->error, "%s: %s", url, curl_easy_strerror(rc));
    }
    curl_slist_free_all(h);
    curl_easy_cleanup(curl);
    if (sink.failed) {
        snprintf(reply->error, sizeof reply->error, "out of memory reading the reply");
        return -1;
    }
    return rc == CURLE_OK ? 0 : -1;
}

void client_reply_free(ClientReply *r)
{
    free(r->body);
    r->body = NULL;
    r->len = 0;
}

void client_print_error(const char *what, const ClientReply *r)
{
    if (r->status == 0) {
        fprintf(stderr, "granary: %s: %s\n", what, r->error[0] ? r->error : "no reply");
        return;
    }
    json_error_t je;
    json_t *doc = r->body ? json_loadb(r->body, r->len, 0, &je) : NULL;
    const char *title = json_string_value(json_object_get(doc, "title"));
    const char *detail = json_string_value(json_object_get(doc, "detail"));
    json_t *e0 = json_array_get(json_object_get(doc, "errors"), 0);
    const char *pointer = json_string_value(json_object_get(e0, "pointer"));
    if (detail) {
        fprintf(stderr, "granary: %s: HTTP %ld %s: %s%s%s\n", what, r->status, title ? title : "",
                pointer ? pointer : "", pointer ? ": " : "", detail);
    } else {
        fprintf(stderr, "granary: %s: HTTP %ld\n", what, r->status);
    }
    json_decref(doc);
}
