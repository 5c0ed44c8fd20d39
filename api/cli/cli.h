/* The `granary` program's commands and the helpers they share. Each command is
 * a function taking its own argv (argv[0] = the command's name) and returning
 * the process exit code: 0 success, 1 the run failed, 2 bad input or usage. */
#ifndef GRANARY_CLI_H
#define GRANARY_CLI_H

#include <stddef.h>
#include <stdio.h>

#include "granary/scene.h"

enum { CLI_OK = 0, CLI_FAILED = 1, CLI_USAGE = 2 };

typedef struct CliCommand {
    const char *name;
    const char *args;    /* usage after the name */
    const char *summary; /* one line for `granary help` */
    int (*run)(int argc, char **argv);
} CliCommand;

int cli_run(int argc, char **argv);
int cli_validate(int argc, char **argv);
int cli_expand(int argc, char **argv);
int cli_info(int argc, char **argv);

/* Reads and validates a scene file. On failure prints "FILE: <path>: <message>"
 * on stderr and returns CLI_USAGE; on success *text (malloc'd, NUL-terminated)
 * holds the document and *scene the validated scene (gr_scene_free). */
int cli_load_scene(const char *file, GrScene *scene, char **text, size_t *len);

/* Prints the summary scalars of a result file (/packing, /derived), after a
 * FAILED or INTERRUPTED banner when the file records such a run; returns CLI_OK
 * for any other file, CLI_FAILED for those (or after printing on stderr why the
 * file cannot be read). */
int cli_print_result_summary(const char *path, FILE *out);

#endif
