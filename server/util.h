/* Small helpers of the daemon: clocks, RFC 3339 times, job ids, paths of a
 * job's files, directory creation and removal. Nothing here touches HTTP or SQL. */
#ifndef GRD_UTIL_H
#define GRD_UTIL_H

#include <stddef.h>

/* Monotonic seconds, for rate limits and latencies. */
double grd_now_s(void);
/* Current UTC time as "2026-01-31T12:00:00.123Z" into buf (>= 32 bytes). */
void grd_rfc3339_now(char *buf, size_t len);

enum { GRD_ID_LEN = 36 };
/* A random UUID (version 4) string into buf (>= 37 bytes). Returns 0 on success. */
int grd_id_new(char *buf);
/* 1 when s is exactly a lowercase UUID (8-4-4-4-12 hex digits), else 0. Only
 * such strings ever become part of a path. */
int grd_id_valid(const char *s);

/* Files of a job: <data_dir>/jobs/<id>/<leaf>. The id must be valid. Returns 0 on
 * success, -1 when the path does not fit. */
int grd_job_path(char *out, size_t len, const char *data_dir, const char *id, const char *leaf);

/* mkdir -p (new folders 0700); returns 0 on success. */
int grd_mkdirs(const char *path);
/* Removes a job directory and the plain files in it (no recursion beyond one level). */
int grd_remove_dir(const char *path);
/* 1 when path exists as a regular file. */
int grd_file_exists(const char *path);
/* Copies a file (used to park a result file the writer would delete). 0 on success. */
int grd_copy_file(const char *from, const char *to);

/* Parses a whole decimal integer / number; 0 on success. */
int grd_parse_long(const char *s, long *out);
int grd_parse_double(const char *s, double *out);

#endif
