/* The dashboard's static files from cfg.web_dir. A path is served only when
 * every segment is made of [A-Za-z0-9._-] and none starts with a dot, so no
 * request can climb out of the directory or reach hidden files, and only when
 * the file, its symbolic links resolved, still lies inside the directory (a
 * link within it is followed, one leading out is not). Pre-compressed
 * "<file>.gz" siblings are sent to clients that accept gzip. */
#include <fcntl.h>
#include <limits.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include "http.h"

static int safe_path(const char *p)
{
    if (p[0] != '/') {
        return 0;
    }
    int seg_start = 1;
    for (const char *c = p + 1; *c; c++) {
        if (*c == '/') {
            if (seg_start) {
                return 0; /* empty segment */
            }
            seg_start = 1;
            continue;
        }
        if (seg_start && *c == '.') {
            return 0;
        }
        seg_start = 0;
        if (!((*c >= 'a' && *c <= 'z') || (*c >= 'A' && *c <= 'Z') || (*c >= '0' && *c <= '9') ||
              *c == '.' || *c == '_' || *c == '-')) {
            return 0;
        }
    }
    return 1;
}

static const char *mime(const char *path)
{
    static const char *const types[][2] = {{".html", "text/html; charset=utf-8"},
                                           {".js", "text/javascript; charset=utf-8"},
                                           {".mjs", "text/javascript; charset=utf-8"},
                                           {".css", "text/css; charset=utf-8"},
                                           {".json", "application/json"},
                                           {".svg", "image/svg+xml"},
                                           {".png", "image/png"},
                                           {".ico", "image/x-icon"},
                                           {".woff2", "font/woff2"},
                                           {".map", "application/json"},
                                           {".txt", "text/plain; charset=utf-8"}};
    const char *dot = strrchr(path, '.');
    for (size_t i = 0; dot && i < sizeof types / sizeof types[0]; i++) {
        if (strcmp(dot, types[i][0]) == 0) {
            return types[i][1];
        }
    }
    return "application/octet-stream";
}

static int inside(const char *dir, const char *path)
{
    char rd[PATH_MAX], rf[PATH_MAX];
    if (!realpath(dir, rd) || !realpath(path, rf)) {
        return 0;
    }
    size_t n = strlen(rd);
    return strncmp(rf, rd, n) == 0 && rf[n] == '/';
}

static int open_regular(const char *dir, const char *path, size_t *size)
{
    if (!inside(dir, path)) {
        return -1;
    }
    int fd = open(path, O_RDONLY | O_CLOEXEC);
    struct stat st;
    if (fd < 0) {
        return -1;
    }
    if (fstat(fd, &st) != 0 || !S_ISREG(st.st_mode)) {
        close(fd);
        return -1;
    }
    *size = (size_t)st.st_size;
    return fd;
}

int grd_route_static(const GrdRequest *rq, GrdResponse *rs)
{
    const char *p = rq->path;
    const char *dir = rq->app->cfg.web_dir;
    if (!dir[0] || !safe_path(strcmp(p, "/") == 0 ? "/index.html" : p)) {
        return 0;
    }
    char file[PATH_MAX], gz[PATH_MAX + 4];
    int n = snprintf(file, sizeof file, "%s%s", dir, strcmp(p, "/") == 0 ? "/index.html" : p);
    if (n < 0 || (size_t)n >= sizeof file) {
        return 0;
    }
    size_t size = 0;
    int fd = -1;
    const char *acc = grd_header(rq, "Accept-Encoding");
    if (acc && strstr(acc, "gzip")) {
        snprintf(gz, sizeof gz, "%s.gz", file);
        fd = open_regular(dir, gz, &size);
        if (fd >= 0) {
            rs->encoding = "gzip";
        }
    }
    if (fd < 0) {
        fd = open_regular(dir, file, &size);
    }
    if (fd < 0) {
        return 0;
    }
    rs->status = 200;
    rs->fd = fd;
    rs->len = size;
    rs->content_type = mime(file);
    return 1;
}
