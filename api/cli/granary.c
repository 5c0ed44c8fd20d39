/* The `granary` program: the command table and dispatch, help and version.
 * A command is one entry in `commands` and one function (cli.h), so the daemon
 * client commands plug in beside the local ones. */
#include <stdio.h>
#include <string.h>

#include "cli.h"
#include "client_commands.h"
#include "granary/sim.h"

static int cli_help(int argc, char **argv);
static int cli_version(int argc, char **argv);

static const CliCommand commands[] = {
    {"run",
     "SCENE.json -o RESULT.h5 [--threads N] [--no-pin] [--sweep K] "
     "[--save-packing FILE [--save-at STAGE]] [--packing FILE] [--quiet]",
     "run a scene and write its result file", cli_run},
    {"validate", "SCENE.json", "check a scene: prints ok or the first error", cli_validate},
    {"expand", "SCENE.json", "print the scene's general form (shorthand expanded)", cli_expand},
    {"info", "RESULT.h5", "print the summary of a result file", cli_info},
    CLIENT_COMMAND_ROWS{"help", "", "this list", cli_help},
    {"--version", "", "print the version", cli_version},
};
enum { NCOMMANDS = sizeof commands / sizeof commands[0] };

static int cli_help(int argc, char **argv)
{
    (void)argc;
    (void)argv;
    printf("granary %s: discrete-element simulation of silo discharges\n\nusage:\n", gr_version());
    for (int i = 0; i < NCOMMANDS; i++)
        printf("  granary %s %s\n      %s\n", commands[i].name, commands[i].args,
               commands[i].summary);
    printf("\nexit status: 0 success, 1 the run failed, 2 bad input or usage\n");
    return CLI_OK;
}

static int cli_version(int argc, char **argv)
{
    (void)argc;
    (void)argv;
    printf("granary %s\n", gr_version());
    return CLI_OK;
}

int main(int argc, char **argv)
{
    if (argc < 2) {
        cli_help(0, NULL);
        return CLI_USAGE;
    }
    const char *name = argv[1];
    if (strcmp(name, "-h") == 0 || strcmp(name, "--help") == 0)
        name = "help";
    if (strcmp(name, "-V") == 0 || strcmp(name, "version") == 0)
        name = "--version";
    for (int i = 0; i < NCOMMANDS; i++)
        if (strcmp(commands[i].name, name) == 0)
            return commands[i].run(argc - 1, argv + 1);
    fprintf(stderr, "granary: unknown command '%s' (see 'granary help')\n", argv[1]);
    return CLI_USAGE;
}
