/* The daemon client commands of the `granary` program: submit, status, wait
 * and fetch talk to a granaryd over HTTP (libcurl). Same convention as cli.h:
 * argv[0] is the command's name; exit 0 success, 1 failed, 2 bad input/usage. */
#ifndef GRANARY_CLIENT_COMMANDS_H
#define GRANARY_CLIENT_COMMANDS_H

int cli_submit(int argc, char **argv);
int cli_status(int argc, char **argv);
int cli_wait(int argc, char **argv);
int cli_fetch(int argc, char **argv);

/* Command-table rows for granary.c, in the CliCommand field order. */
#define CLIENT_COMMAND_ROWS                                                                        \
    {"submit", "SCENE.json [--url URL] [--token T] [--sweep W1,W2,...] [--priority P]",            \
     "queue a scene on a granaryd; prints the job id", cli_submit},                                \
        {"status", "JOB_ID [--url URL] [--token T] [--json]", "show a job's status", cli_status},  \
        {"wait", "JOB_ID [--url URL] [--token T] [--interval S] [--timeout S]",                    \
         "follow a job (and a sweep's children) until it ends; exit 0 when successful", cli_wait}, \
        {"fetch",                                                                                  \
         "JOB_ID [-o FILE] [--what file|summary|series|flow|blocks|field|profile] [--name N] "     \
         "[--z Z | --r R] [--block K] [--size S] [--names A,B] [--csv] [--url URL] [--token T]",   \
         "download a job's result file or one of its views", cli_fetch},

#endif
