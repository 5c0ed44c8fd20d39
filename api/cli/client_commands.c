/* `granary submit|status|wait|fetch`: the daemon's client. Scenes are checked
 * by the daemon (the same validator as `granary validate`), so the client
 * sends the file as it is and shows the daemon's JSON pointer on rejection. */
#include "client_commands.h"

#include <errno.h>
#include <jansson.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "client_http.h"

enum { C_OK = 0, C_FAILED = 1, C_USAGE = 2 };

/* `granary <cmd> --help`: the usage line of the command table row. */
static int wants_help(int argc, char **argv, const char *usage)
{
    for (int i = 1; i < argc; i++) {
        if (strcmp(argv[i], "--help") == 0 || strcmp(argv[i], "-h") == 0) {
            printf("usage: granary %s %s\n", argv[0], usage);
            return 1;
        }
    }
    return 0;
}

/* A job id as the daemon makes them; anything else never reaches a URL. */
static int id_ok(const char *s)
{
    if (strlen(s) != 36) {
        return 0;
    }
    for (int i = 0; i < 36; i++) {
        char c = s[i];
        int dash = i == 8 || i == 13 || i == 18 || i == 23;
        if (dash ? c != '-' : !((c >= '0' && c <= '9') || (c >= 'a' && c <= 'f'))) {
            return 0;
        }
    }
    return 1;
}

static int parse_number(const char *s, double *out)
{
    char *end;
    errno = 0;
    *out = strtod(s, &end);
    return (s[0] && !*end && !errno && isfinite(*out)) ? 0 : -1;
}

static void sleep_s(double s)
{
    struct timespec ts = {(time_t)s, (long)((s - (double)(time_t)s) * 1e9)};
    nanosleep(&ts, NULL);
}

int cli_submit(int argc, char **argv)
{
    if (wants_help(argc, argv,
                   "SCENE.json [--url URL] [--token T] [--sweep W1,W2,...] [--priority P]")) {
        return C_OK;
    }
    ClientConn c;
    client_conn_init(&c);
    const char *file = NULL, *sweep = NULL;
    long priority = 0;
    int has_priority = 0;
    for (int i = 1; i < argc; i++) {
        int o = client_conn_option(&c, argc, argv, &i);
        if (o < 0) {
            return C_USAGE;
        } else if (o) {
            continue;
        } else if (strcmp(argv[i], "--sweep") == 0 && i + 1 < argc) {
            sweep = argv[++i];
        } else if (strcmp(argv[i], "--priority") == 0 && i + 1 < argc) {
            char *end;
            priority = strtol(argv[++i], &end, 10);
            if (*end) {
                fprintf(stderr, "granary submit: --priority needs an integer\n");
                return C_USAGE;
            }
            has_priority = 1;
        } else if (argv[i][0] != '-' && !file) {
            file = argv[i];
        } else {
            fprintf(stderr, "granary submit: unexpected argument '%s'\n", argv[i]);
            return C_USAGE;
        }
    }
    if (!file) {
        fprintf(stderr, "usage: granary submit SCENE.json [--url URL] [--token T] "
                        "[--sweep W1,W2,...] [--priority P]\n");
        return C_USAGE;
    }
    json_error_t je;
    json_t *scene = json_load_file(file, JSON_REJECT_DUPLICATES, &je);
    if (!scene) {
        fprintf(stderr, "granary submit: %s: line %d, column %d: %s\n", file, je.line, je.column,
                je.text);
        return C_USAGE;
    }
    json_t *inputs = json_object();
    json_object_set_new(inputs, "scene", scene);
    if (has_priority) {
        json_object_set_new(inputs, "priority", json_integer(priority));
    }
    if (sweep) {
        json_t *ws = json_array();
        char *copy = strdup(sweep), *save = NULL;
        for (char *tok = strtok_r(copy, ",", &save); tok; tok = strtok_r(NULL, ",", &save)) {
            double w;
            if (parse_number(tok, &w) != 0) {
                fprintf(stderr, "granary submit: --sweep: '%s' is not a number\n", tok);
                free(copy);
                json_decref(ws);
                json_decref(inputs);
                return C_USAGE;
            }
            json_array_append_new(ws, json_real(w));
        }
        free(copy);
        json_object_set_new(inputs, "overweights", ws);
    }
    json_t *doc = json_pack("{s:o}", "inputs", inputs);
    char *body = json_dumps(doc, JSON_COMPACT | JSON_REAL_PRECISION(17));
    json_decref(doc);
    if (!body) {
        fprintf(stderr, "granary submit: out of memory\n");
        return C_FAILED;
    }
    ClientReply r;
    const char *path =
        sweep ? "/processes/silo-sweep/execution" : "/processes/silo-discharge/execution";
    int rc = client_request(&c, "POST", path, body, NULL, NULL, &r);
    free(body);
    if (rc != 0 || r.status != 201) {
        client_print_error("submit", &r);
        int usage = r.status == 400 || r.status == 413;
        client_reply_free(&r);
        return usage ? C_USAGE : C_FAILED;
    }
    json_t *st = json_loadb(r.body, r.len, 0, &je);
    const char *id = json_string_value(json_object_get(st, "jobID"));
    if (id) {
        printf("%s\n", id);
    }
    json_decref(st);
    client_reply_free(&r);
    return id ? C_OK : C_FAILED;
}

/* One line about a statusInfo document. */
static void print_status(const json_t *st, FILE *out)
{
    const json_t *g = json_object_get(st, "granary");
    const char *stage = json_string_value(json_object_get(g, "stage"));
    const char *err = json_string_value(json_object_get(g, "error"));
    json_t *eta = json_object_get(g, "eta_s");
    fprintf(out, "%s %s %5.1f%%", json_string_value(json_object_get(st, "jobID")),
            json_string_value(json_object_get(st, "status")),
            json_number_value(json_object_get(st, "progress")));
    if (stage && *stage) {
        fprintf(out, " stage %s, step %lld, t = %.4g s, %lld grains in silo", stage,
                (long long)json_integer_value(json_object_get(g, "step")),
                json_number_value(json_object_get(g, "sim_time")),
                (long long)json_integer_value(json_object_get(g, "grains_in_silo")));
    }
    if (json_is_number(eta)) {
        fprintf(out, ", ETA %.0f s", json_number_value(eta));
    }
    const char *msg = json_string_value(json_object_get(st, "message"));
    if (msg && *msg) {
        fprintf(out, " - %s", msg);
    }
    if (err && *err) {
        fprintf(out, " (%s)", err);
    }
    fputc('\n', out);
}

static int get_status(const ClientConn *c, const char *id, const char *etag, ClientReply *r,
                      json_t **doc)
{
    char path[96];
    snprintf(path, sizeof path, "/jobs/%s", id);
    *doc = NULL;
    if (client_request(c, "GET", path, NULL, etag, NULL, r) != 0) {
        return -1;
    }
    if (r->status == 200) {
        json_error_t je;
        *doc = json_loadb(r->body, r->len, 0, &je);
        return *doc ? 0 : -1;
    }
    return r->status == 304 ? 0 : -1;
}

static int id_args(int argc, char **argv, ClientConn *c, const char **id, int *json_out,
                   double *interval, double *timeout)
{
    *id = NULL;
    for (int i = 1; i < argc; i++) {
        int o = client_conn_option(c, argc, argv, &i);
        if (o < 0) {
            return -1;
        } else if (o) {
            continue;
        } else if (json_out && strcmp(argv[i], "--json") == 0) {
            *json_out = 1;
        } else if (interval && strcmp(argv[i], "--interval") == 0 && i + 1 < argc) {
            if (parse_number(argv[++i], interval) != 0 || *interval < 0.05) {
                fprintf(stderr, "granary: --interval needs seconds >= 0.05\n");
                return -1;
            }
        } else if (timeout && strcmp(argv[i], "--timeout") == 0 && i + 1 < argc) {
            if (parse_number(argv[++i], timeout) != 0 || *timeout <= 0) {
                fprintf(stderr, "granary: --timeout needs seconds > 0\n");
                return -1;
            }
        } else if (!*id && argv[i][0] != '-') {
            *id = argv[i];
        } else {
            fprintf(stderr, "granary %s: unexpected argument '%s'\n", argv[0], argv[i]);
            return -1;
        }
    }
    if (!*id || !id_ok(*id)) {
        fprintf(stderr, "granary %s: give a job id (as printed by granary submit)\n", argv[0]);
        return -1;
    }
    return 0;
}

int cli_status(int argc, char **argv)
{
    if (wants_help(argc, argv, "JOB_ID [--url URL] [--token T] [--json]")) {
        return C_OK;
    }
    ClientConn c;
    client_conn_init(&c);
    const char *id;
    int as_json = 0;
    if (id_args(argc, argv, &c, &id, &as_json, NULL, NULL) != 0) {
        return C_USAGE;
    }
    ClientReply r;
    json_t *doc;
    if (get_status(&c, id, NULL, &r, &doc) != 0) {
        client_print_error("status", &r);
        client_reply_free(&r);
        return C_FAILED;
    }
    if (as_json) {
        fwrite(r.body, 1, r.len, stdout);
        fputc('\n', stdout);
    } else {
        print_status(doc, stdout);
    }
    json_decref(doc);
    client_reply_free(&r);
    return C_OK;
}

static int terminal(const char *s)
{
    return s && (strcmp(s, "successful") == 0 || strcmp(s, "failed") == 0 ||
                 strcmp(s, "dismissed") == 0);
}

/* Polls one job with If-None-Match until it ends; returns its final status doc. */
static json_t *follow(const ClientConn *c, const char *id, double interval, double deadline)
{
    char etag[128] = "";
    json_t *last = NULL;
    for (;;) {
        ClientReply r;
        json_t *doc;
        if (get_status(c, id, etag, &r, &doc) != 0) {
            client_print_error("wait", &r);
            client_reply_free(&r);
            json_decref(last);
            return NULL;
        }
        if (doc) {
            snprintf(etag, sizeof etag, "%s", r.etag);
            print_status(doc, stderr);
            json_decref(last);
            last = doc;
        }
        client_reply_free(&r);
        if (last && terminal(json_string_value(json_object_get(last, "status")))) {
            return last;
        }
        if (deadline > 0 && (double)time(NULL) > deadline) {
            fprintf(stderr, "granary wait: %s still not finished at the timeout\n", id);
            json_decref(last);
            return NULL;
        }
        sleep_s(interval);
    }
}

int cli_wait(int argc, char **argv)
{
    if (wants_help(argc, argv, "JOB_ID [--url URL] [--token T] [--interval S] [--timeout S]")) {
        return C_OK;
    }
    ClientConn c;
    client_conn_init(&c);
    const char *id;
    double interval = 1.0, timeout = 0;
    if (id_args(argc, argv, &c, &id, NULL, &interval, &timeout) != 0) {
        return C_USAGE;
    }
    double deadline = timeout > 0 ? (double)time(NULL) + timeout : 0;
    json_t *doc = follow(&c, id, interval, deadline);
    if (!doc) {
        return C_FAILED;
    }
    int ok = strcmp(json_string_value(json_object_get(doc, "status")), "successful") == 0;
    /* A sweep is done when its children are. */
    json_t *kids = json_object_get(json_object_get(doc, "granary"), "children");
    size_t i;
    json_t *k;
    json_array_foreach(kids, i, k)
    {
        const char *kid = json_string_value(json_object_get(k, "jobID"));
        json_t *kd = kid && id_ok(kid) ? follow(&c, kid, interval, deadline) : NULL;
        ok =
            ok && kd && strcmp(json_string_value(json_object_get(kd, "status")), "successful") == 0;
        json_decref(kd);
    }
    json_decref(doc);
    return ok ? C_OK : C_FAILED;
}

/* Appends "&key=value" (or "?key=value") with the value URL-encoded. */
static int add_param(char *q, size_t cap, const char *key, const char *value)
{
    size_t n = strlen(q);
    int w = snprintf(q + n, cap - n, "%c%s=", n ? '&' : '?', key);
    if (w < 0 || (size_t)w >= cap - n) {
        return -1;
    }
    n += (size_t)w;
    for (const unsigned char *p = (const unsigned char *)value; *p; p++) {
        int plain = (*p >= 'a' && *p <= 'z') || (*p >= 'A' && *p <= 'Z') ||
                    (*p >= '0' && *p <= '9') || *p == '.' || *p == '-' || *p == '_' || *p == ',';
        if (n + 4 >= cap) {
            return -1;
        }
        n += (size_t)(plain ? snprintf(q + n, cap - n, "%c", *p)
                            : snprintf(q + n, cap - n, "%%%02X", *p));
    }
    return 0;
}

int cli_fetch(int argc, char **argv)
{
    if (wants_help(argc, argv,
                   "JOB_ID [-o FILE] [--what file|summary|series|flow|blocks|field|profile] "
                   "[--name N] [--z Z | --r R] [--block K] [--size S] [--names A,B] [--csv] "
                   "[--url URL] [--token T]")) {
        return C_OK;
    }
    static const char *const params[] = {"name", "names", "z",  "r",      "block",
                                         "size", "t0",    "t1", "scaled", "max_points"};
    ClientConn c;
    client_conn_init(&c);
    const char *id = NULL, *outfile = NULL, *what = "file";
    char query[1024] = "";
    int csv = 0;
    for (int i = 1; i < argc; i++) {
        int o = client_conn_option(&c, argc, argv, &i);
        if (o < 0) {
            return C_USAGE;
        }
        if (o) {
            continue;
        }
        const char *a = argv[i];
        int matched = 0;
        if (strcmp(a, "-o") == 0 && i + 1 < argc) {
            outfile = argv[++i];
            matched = 1;
        } else if (strcmp(a, "--what") == 0 && i + 1 < argc) {
            what = argv[++i];
            matched = 1;
        } else if (strcmp(a, "--csv") == 0) {
            csv = 1;
            matched = 1;
        }
        for (size_t p = 0; !matched && p < sizeof params / sizeof params[0]; p++) {
            if (strncmp(a, "--", 2) == 0 && strcmp(a + 2, params[p]) == 0 && i + 1 < argc) {
                if (add_param(query, sizeof query, params[p], argv[++i]) != 0) {
                    fprintf(stderr, "granary fetch: query too long\n");
                    return C_USAGE;
                }
                matched = 1;
            }
        }
        if (!matched && a[0] != '-' && !id) {
            id = a;
            matched = 1;
        }
        if (!matched) {
            fprintf(stderr, "granary fetch: unexpected argument '%s'\n", a);
            return C_USAGE;
        }
    }
    if (!id || !id_ok(id)) {
        fprintf(stderr, "granary fetch: give a job id (as printed by granary submit)\n");
        return C_USAGE;
    }
    static const char *const views[] = {"file",   "summary", "series",  "flow",
                                        "blocks", "field",   "profile", NULL};
    int known = 0;
    for (const char *const *v = views; *v; v++) {
        known |= strcmp(*v, what) == 0;
    }
    if (!known) {
        fprintf(stderr, "granary fetch: --what must be file, summary, series, flow, blocks, "
                        "field or profile\n");
        return C_USAGE;
    }
    if (csv) {
        add_param(query, sizeof query, "format", "csv");
    }
    char path[1200], fallback[64];
    snprintf(path, sizeof path, "/jobs/%s/results/%s%s", id, what, query);
    if (!outfile && strcmp(what, "file") == 0) {
        snprintf(fallback, sizeof fallback, "%s.h5", id);
        outfile = fallback;
    }
    char tmp[1100];
    FILE *out = stdout;
    if (outfile) {
        snprintf(tmp, sizeof tmp, "%s.part", outfile);
        out = fopen(tmp, "wb");
        if (!out) {
            fprintf(stderr, "granary fetch: cannot write %s: %s\n", tmp, strerror(errno));
            return C_FAILED;
        }
    }
    ClientReply r;
    int rc = client_request(&c, "GET", path, NULL, NULL, out, &r);
    int ok = rc == 0 && r.status == 200;
    if (outfile) {
        ok = (fclose(out) == 0) && ok;
        if (ok && rename(tmp, outfile) != 0) {
            fprintf(stderr, "granary fetch: cannot write %s: %s\n", outfile, strerror(errno));
            remove(tmp);
            client_reply_free(&r);
            return C_FAILED;
        }
        if (!ok) {
            remove(tmp);
        }
    } else if (ok && strcmp(what, "file") != 0) {
        fflush(stdout);
    }
    if (!ok) {
        client_print_error("fetch", &r);
        client_reply_free(&r);
        return r.status == 400 ? C_USAGE : C_FAILED;
    }
    if (outfile) {
        fprintf(stderr, "wrote %s\n", outfile);
    }
    client_reply_free(&r);
    return C_OK;
}
